"""Fixtures of the render tests."""

import numpy as np
import pytest


@pytest.fixture(scope="session")
def box_mesh():
    """A maker of axis-aligned box meshes of one scene class (a ``SCENE`` name or id),
    with a plain material: ``box_mesh(name, lo, hi, scene_class, colour=(r, g, b),
    roughness=0.9, **material_or_mesh_fields)``; ``base_color_map``, ``metallic`` go to
    the material, anything else (``casts_shadow``) to the mesh."""
    from rastergen.core.primitives import box
    from rastergen.labels import SCENE
    from rastergen.scene import Material, SceneMesh

    def make(name, lo, hi, scene_class, colour=(0.3, 0.3, 0.3), roughness=0.9, **extra):
        material = {k: extra.pop(k) for k in ("base_color_map", "metallic") if k in extra}
        v, n, f = box(lo, hi)
        cls = SCENE.by_name(scene_class).id if isinstance(scene_class, str) else scene_class
        return SceneMesh(
            name,
            v.astype(np.float32),
            n.astype(np.float32),
            np.zeros((len(v), 2), np.float32),
            f.astype(np.uint32),
            Material(name, base_color=(*colour[:3], 1.0), roughness=roughness, **material),
            scene_class=cls,
            **extra,
        )

    return make


@pytest.fixture(scope="session")
def quickstart_run(tmp_path_factory):
    """The main job's building run (``configs/quickstart.yaml`` at its real size: the
    damaged, textured building with its spall reliefs, rebar and crack fields in its city
    block), built once for the render tests that check a property over its 55 views."""
    from pathlib import Path

    from rastergen.pipeline import BuildingRun, load_config

    cache = tmp_path_factory.mktemp("panels")
    path = Path(__file__).resolve().parents[2] / "configs" / "quickstart.yaml"
    config = load_config(path, {"structure": {"local": {"cache_dir": str(cache)}}})
    return BuildingRun(config, base_dir=path.parent)

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from rastergen.geometry.export import export_glb, summary
from rastergen.labels import COMPONENT_CLASS

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def glb(small_building) -> bytes:
    return export_glb(small_building)


def test_glb_round_trips_through_trimesh(small_building, glb):
    scene = trimesh.load(io.BytesIO(glb), file_type="glb")
    assert len(scene.geometry) == len(small_building.components)
    names = {c.name: c for c in small_building.components}
    for name, mesh in scene.geometry.items():
        comp = names[name]
        assert mesh.metadata["instance_id"] == comp.instance_id
        assert mesh.metadata["class"] == comp.cls.key
        assert mesh.metadata["panel"]["width"] == pytest.approx(comp.panel.width)
        assert len(mesh.faces) == comp.triangle_count
        rgb = tuple(mesh.visual.material.baseColorFactor[:3])
        assert rgb == COMPONENT_CLASS.labels[int(comp.cls)].color
        assert np.allclose(mesh.visual.uv, comp.mesh.uvs, atol=1e-6)


def test_glb_is_y_up(small_building, glb):
    scene = trimesh.load(io.BytesIO(glb), file_type="glb")
    lo, hi = scene.bounds
    blo, bhi = small_building.bounds()
    assert hi[1] == pytest.approx(bhi[2])  # building height along glTF +Y
    assert lo[2] == pytest.approx(-bhi[1]) and hi[2] == pytest.approx(-blo[1])


_EXPORT = """
import hashlib, sys
import yaml
from rastergen.spec import parse_config
from rastergen.geometry import build_building
from rastergen.geometry.export import export_glb
family = yaml.safe_load(open(sys.argv[2]))
cfg = parse_config({"seed": int(sys.argv[1]), "family": family})
print(hashlib.sha256(export_glb(build_building(cfg.building_spec()))).hexdigest())
"""


def _digest_in_fresh_process(seed: int, family_file) -> str:
    out = subprocess.run(
        [sys.executable, "-c", _EXPORT, str(seed), str(family_file)],
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.strip()


def test_same_config_and_seed_give_byte_identical_glb():
    fam = REPO / "configs" / "families" / "narrow.yaml"
    a = _digest_in_fresh_process(4, fam)
    b = _digest_in_fresh_process(4, fam)
    c = _digest_in_fresh_process(5, fam)
    assert a == b
    assert a != c


def test_summary_counts_and_bounds(small_building):
    info = summary(small_building, seed=3, seed_path="3:building/0")
    assert info["component_total"] == len(small_building.components)
    assert info["components"]["wall"] == 30
    assert info["triangles"] == small_building.triangle_count
    assert json.loads(json.dumps(info)) == info  # plain data
    lo, hi = small_building.bounds()
    assert info["bounding_box_m"]["max"][2] == pytest.approx(hi[2])
    assert info["bounding_box_m"]["min"][1] == pytest.approx(lo[1])

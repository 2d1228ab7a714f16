"""Small prepared scenes made without a GL context (the store is CPU-only)."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from rastergen.core.primitives import box
from rastergen.core.scene import CrackMap, Lod, Material, SceneMesh
from rastergen.render.upload import LodTable, UploadPlan, plan_upload
from rastergen.store.prepared import PreparedScene


def _mesh(name, lo, hi, material, **kw) -> SceneMesh:
    v, n, f = box(lo, hi)
    uv = np.zeros((len(v), 2), np.float32)
    uv[:, 0] = (v[:, 0] - v[:, 0].min()) / max(np.ptp(v[:, 0]), 1e-9)
    uv[:, 1] = (v[:, 2] - v[:, 2].min()) / max(np.ptp(v[:, 2]), 1e-9)
    return SceneMesh(
        name, v.astype(np.float32), n.astype(np.float32), uv, f.astype(np.uint32), material, **kw
    )


def _lod(lo, hi, below: float) -> Lod:
    m = _mesh("level", lo, hi, None)
    return Lod(below, m.vertices, m.normals, m.uvs, m.faces)


def tiny_meshes(seed: int = 0) -> tuple[SceneMesh, ...]:
    """Every way a mesh carries maps: all maps on a page (with damage and cracks, and a
    relief sharing its material and damage map), an RGBA base map, a metallic-roughness
    map of another size than its normal map (own textures), and no maps at all."""
    rng = np.random.default_rng(seed)

    def img(h, w, c):
        return rng.integers(0, 256, (h, w, c), dtype=np.uint8)

    damage = rng.integers(0, 4, (32, 48), dtype=np.uint8)
    cracks = CrackMap(img(32, 48, 3), 0.8, 6.0)  # offsets and width factors
    wall = Material(
        "wall", (0.9, 0.8, 0.7, 1.0), 0.7, 0.0, img(32, 48, 3), img(32, 48, 3), img(32, 48, 3)
    )
    rgba = Material("rgba", (1.0, 1.0, 1.0, 1.0), 0.5, 0.2, img(16, 16, 4))
    mixed = Material(
        "mixed", (1.0, 1.0, 1.0, 1.0), 0.9, 0.0, img(20, 24, 3), img(20, 24, 3), img(10, 12, 3)
    )
    plain = Material("plain", (0.2, 0.3, 0.4, 1.0), 0.3, 1.0)
    return (
        _mesh("wall", (0, 0, 0), (4, 0.2, 3), wall, component_class=3, instance_id=1,
              damage_state=3, damage_map=damage, crack_map=cracks, cut=True, scene_class=1),
        _mesh("wall/relief", (0, 0.2, 0), (4, 0.25, 3), wall, instance_id=1,
              damage_map=damage, inside_spall=True, scene_class=1,
              coarser=(_lod((0, 0.21, 0), (4, 0.25, 3), 100.0),
                       _lod((0, 0.22, 0), (4, 0.25, 3), 50.0))),
        _mesh("sign", (5, 0, 0), (6, 0.1, 1), rgba, instance_id=2, scene_class=2),
        _mesh("odd", (7, 0, 0), (8, 1, 1), mixed, instance_id=3, scene_class=2),
        _mesh("ground", (-10, -10, -0.1), (10, 10, 0), plain, casts_shadow=False, scene_class=3),
    )  # fmt: skip


def tiny_prepared(seed: int = 0) -> PreparedScene:
    meshes = tiny_meshes(seed)
    return PreparedScene(meshes, plan_upload(meshes), {"spec": {"name": "tiny"}, "seed": seed})


@pytest.fixture
def tiny():
    """``tiny_prepared``: a small prepared scene with every kind of map layout."""
    return tiny_prepared


_MESH = ("vertices", "normals", "uvs", "faces", "damage_map")
_MAPS = ("base_color_map", "normal_map", "metallic_roughness_map")
_IDS = ("component_class", "instance_id", "damage_state", "cut", "inside_spall",
        "casts_shadow", "scene_class", "name")  # fmt: skip


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)


def assert_same_scene(a: PreparedScene, b: PreparedScene) -> None:
    assert len(a.meshes) == len(b.meshes)
    for x, y in zip(a.meshes, b.meshes, strict=True):
        for f in _MESH:
            assert _same(getattr(x, f), getattr(y, f)), (x.name, f)
        for f in _IDS:
            assert getattr(x, f) == getattr(y, f), (x.name, f)
        assert len(x.coarser) == len(y.coarser), x.name
        for c, d in zip(x.coarser, y.coarser, strict=True):
            assert c.below_px_per_m == d.below_px_per_m
            assert all(_same(getattr(c, f), getattr(d, f)) for f in _MESH[:4]), x.name
        for f in _MAPS:
            assert _same(getattr(x.material, f), getattr(y.material, f)), (x.name, f)
        mx, my = x.material, y.material
        assert (mx.name, mx.base_color, mx.roughness, mx.metallic) == (
            my.name, my.base_color, my.roughness, my.metallic)  # fmt: skip
        assert (x.crack_map is None) == (y.crack_map is None)
        if x.crack_map is not None:
            assert _same(x.crack_map.offsets, y.crack_map.offsets)
            assert (x.crack_map.half_width, x.crack_map.range) == (
                y.crack_map.half_width, y.crack_map.range)  # fmt: skip
    assert a.record == b.record
    assert_same_plan(a.plan, b.plan)


def assert_same_plan(p: UploadPlan, q: UploadPlan) -> None:
    assert _same(p.vertices, q.vertices) and _same(p.indices, q.indices)
    assert p.groups == q.groups and p.sources == q.sources
    assert _same(p.bounds, q.bounds) and _same(p.caster_bounds, q.caster_bounds)
    assert (p.lods is None) == (q.lods is None)
    if p.lods is not None:
        for f in fields(LodTable):
            assert _same(getattr(p.lods, f.name), getattr(q.lods, f.name)), f.name
    assert [t.kind for t in p.textures] == [t.kind for t in q.textures]
    for s, t in zip(p.textures, q.textures, strict=True):
        assert len(s.levels) == len(t.levels)
        assert all(_same(x, y) for x, y in zip(s.levels, t.levels, strict=True))


@pytest.fixture
def same_scene():
    """``assert_same_scene``: every array, map, id and the plan equal."""
    return assert_same_scene


@pytest.fixture
def same_plan():
    return assert_same_plan

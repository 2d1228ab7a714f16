"""Abutting coplanar faces share their edges' end points (no T-junctions)."""

from __future__ import annotations

import numpy as np
import trimesh

from rastergen.geometry.conform import conform
from rastergen.geometry.mesh import MeshBuilder


def _box(lo, hi):
    b = MeshBuilder(texel_m=0.01)
    b.box("", lo, hi)
    return b.build()[0]


def _area(mesh) -> float:
    return float(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).area)


def test_a_long_face_is_split_where_a_flush_neighbours_corners_touch_it():
    # a 4 m "slab" over a 0.4 m "column" flush with its -y face (as at a perimeter column)
    slab, column = _box((0, 0, 3.0), (4, 1, 3.2)), _box((1.0, 0, 0), (1.4, 0.4, 3.0))
    slab2, column2 = conform([slab, column])
    # the column touches nothing inside its own edges: unchanged
    assert column2 is column
    # the slab's edges through (1.0, 0, 3.0) and (1.4, 0, 3.0) now end there
    corners = {tuple(np.round(p, 9)) for p in column.vertices if p[1] == 0 and p[2] == 3.0}
    assert corners == {(1.0, 0.0, 3.0), (1.4, 0.0, 3.0)}
    for c in corners:
        assert np.any(np.all(np.isclose(slab2.vertices, c, atol=1e-12), axis=1)), c
    # same surface, same UV mapping (affine on each face), same charts
    assert np.isclose(_area(slab2), _area(slab), rtol=1e-12)
    assert set(slab2.face_chart) == set(slab.face_chart)
    t = trimesh.Trimesh(slab2.vertices, slab2.faces)  # merged: watertight as before
    assert t.is_watertight and t.is_winding_consistent
    assert np.isclose(t.volume, 4 * 1 * 0.2)
    # a point on the split edge keeps the UV its face maps it to
    bottom_front = slab.face_chart[np.argmax(slab.normals[slab.faces[:, 0]][:, 1] < -0.5)]
    tri = np.nonzero(slab2.face_chart == bottom_front)[0]
    uv_of = {tuple(np.round(slab2.vertices[i], 9)): slab2.uvs[i] for i in slab2.faces[tri].ravel()}
    lo = uv_of[(0.0, 0.0, 3.0)]
    hi = uv_of[(4.0, 0.0, 3.0)]
    assert np.allclose(uv_of[(1.0, 0.0, 3.0)], lo + 0.25 * (hi - lo), atol=1e-6)


def test_faces_that_meet_at_an_angle_or_face_away_are_left_alone():
    # a box standing on a plate's top face: its corners lie inside the plate's face,
    # not on an edge; and a box beside the plate whose top edge meets the plate's side
    # face at a right angle
    plate = _box((0, 0, -0.2), (4, 4, 0))
    post = _box((1, 1, 0), (1.5, 1.5, 2))
    side = _box((4, 1, -0.5), (5, 2, 0.5))  # its -x face touches the plate's +x face
    out = conform([plate, post, side])
    assert out[1] is post
    # the plate's +x face edges pass the side box's -x corners, but those corners lie on
    # a face looking the other way (-x against +x): nothing to split there
    assert out[0] is plate and out[2] is side

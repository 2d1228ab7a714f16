"""Geometry of the procedural building, checked against hand counts, analytic areas
and exact boolean volumes (manifold3d), not against the builder's own bookkeeping."""

from __future__ import annotations

from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh

from rastergen.geometry import build_building
from rastergen.labels import ComponentClass as C
from rastergen.spec import load_config
from rastergen.tolerances import TOL

REPO = Path(__file__).resolve().parents[2]
PRESETS = sorted((REPO / "configs" / "buildings").glob("*.yaml"))
OUTWARD = {"south": (0, -1, 0), "east": (1, 0, 0), "north": (0, 1, 0), "west": (-1, 0, 0)}


def test_component_counts_of_the_small_building(small_building):
    # counted by hand from tests/conftest.py: 3 stories, 3 x 2 bays
    assert small_building.counts() == {
        "column": 4 * 3 * 3,
        "beam": 3 * (3 * 3 + 2 * 4),
        "slab": 3,
        "wall": 3 * 2 * (3 + 2),
        "window_pane": 5 + 6 + 9,  # south (2 + 3), east (2 x 3), north (3 x 3)
        "window_frame": 20,
        "door": 3,
        "balcony": 2 * 2 + 3,
        "railing": 7,
        "parapet": 4,
    }


@pytest.mark.parametrize("preset", PRESETS, ids=lambda p: p.stem)
def test_component_counts_of_every_preset(preset):
    spec = load_config(preset).building_spec()
    n, bx, by = spec.stories, spec.bays_x, spec.bays_y
    counts = build_building(spec).counts()
    assert counts["column"] == (bx + 1) * (by + 1) * n
    assert counts["beam"] == n * (bx * (by + 1) + by * (bx + 1))
    assert counts["slab"] == n
    assert counts["wall"] == n * 2 * (bx + by)
    assert counts["parapet"] == 4
    assert counts["window_pane"] == counts["window_frame"]
    assert counts["railing"] == counts["balcony"]


def test_ids_names_and_parents(small_building):
    comps = small_building.components
    assert [c.instance_id for c in comps] == list(range(1, len(comps) + 1))
    assert len({c.name for c in comps}) == len(comps)
    by_id = {c.instance_id: c for c in comps}
    for c in comps:
        if c.cls in (C.WINDOW_PANE, C.WINDOW_FRAME, C.DOOR):
            assert by_id[c.parent].cls == C.WALL and by_id[c.parent].facade == c.facade
        if c.cls == C.RAILING:
            assert by_id[c.parent].cls == C.BALCONY


def _triangle_areas_normals(mesh):
    v = mesh.vertices[mesh.faces]
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area = np.linalg.norm(cross, axis=1) / 2
    return area, cross / (2 * area[:, None])


def _exterior_wall_area(building, facade):
    total = 0.0
    for c in building.components:
        if c.cls == C.WALL and c.facade == facade:
            area, normal = _triangle_areas_normals(c.mesh)
            total += area[normal @ np.asarray(OUTWARD[facade], float) > 0.999].sum()
    return total


def _analytic_wall_area(spec, facade, opening_area):
    """Facade envelope minus column strips, floor bands (slab + beam) and openings."""
    along = spec.bay_widths_x if facade in ("south", "north") else spec.bay_widths_y
    col = spec.column.width_x if facade in ("south", "north") else spec.column.width_y
    envelope_width = sum(along) + col
    height = sum(spec.story_heights)
    net_width = envelope_width - (len(along) + 1) * col
    return net_width * (height - spec.stories * spec.beam.depth) - opening_area


def test_wall_area_per_facade_of_the_small_building(small_spec, small_building):
    openings = {  # by hand from the config: (count, width, height)
        "south": 3 * 1.0 * 2.2 + 5 * 1.4 * 1.2,
        "east": 6 * 1.0 * 1.0,
        "north": 9 * 2.0 * 1.3,
        "west": 0.0,
    }
    for facade, holes in openings.items():
        got = _exterior_wall_area(small_building, facade)
        want = _analytic_wall_area(small_spec, facade, holes)
        assert got == pytest.approx(want, rel=TOL.facade_area), facade


@pytest.mark.parametrize("preset", PRESETS[::3], ids=lambda p: p.stem)
def test_wall_area_per_facade_of_presets(preset):
    spec = load_config(preset).building_spec()
    building = build_building(spec)
    for facade in OUTWARD:
        holes = 0.0
        for story in range(1, spec.stories + 1):
            for bay in range(spec.facade_bays(facade)):
                _, op = spec.opening_at(facade, story, bay)
                holes += 0.0 if op.kind == "none" else op.width * op.height
        got = _exterior_wall_area(building, facade)
        assert got == pytest.approx(_analytic_wall_area(spec, facade, holes), rel=TOL.facade_area)


def _bodies(building):
    """Every closed solid as (component index, manifold, aabb)."""
    out = []
    for ci, c in enumerate(building.components):
        for body in np.unique(c.mesh.face_body):
            tri = trimesh.Trimesh(c.mesh.vertices, c.mesh.faces[c.mesh.face_body == body])
            assert tri.is_watertight and tri.is_winding_consistent and tri.volume > 0, c.name
            mesh = manifold3d.Mesh64(
                vert_properties=np.ascontiguousarray(tri.vertices, np.float64),
                tri_verts=np.ascontiguousarray(tri.faces, np.uint64),
            )
            out.append((ci, manifold3d.Manifold(mesh), tri.bounds))
    return out


def overlaps(building, tol=TOL.overlap_volume):
    """Pairs of components whose solids share more than ``tol`` cubic metres."""
    bodies = _bodies(building)
    lo = np.array([b[2][0] for b in bodies])
    hi = np.array([b[2][1] for b in bodies])
    found = []
    for i in range(len(bodies)):
        gap = np.minimum(hi[i], hi[i + 1 :]) - np.maximum(lo[i], lo[i + 1 :])
        for j in np.nonzero((gap > 1e-6).all(axis=1))[0] + i + 1:
            if bodies[i][0] == bodies[j][0]:
                continue
            vol = (bodies[i][1] ^ bodies[j][1]).volume()
            if vol > tol:
                found.append(
                    (
                        building.components[bodies[i][0]].name,
                        building.components[bodies[j][0]].name,
                        vol,
                    )
                )
    return found


def test_no_two_components_interpenetrate(small_building):
    assert overlaps(small_building) == []


def test_the_overlap_check_finds_a_real_overlap(small_spec):
    # beams wider than the columns (which validation forbids) cross at every joint
    spec = small_spec.model_copy(update={"beam": small_spec.beam.model_copy(update={"width": 0.6})})
    found = overlaps(build_building(spec))
    assert found and all(a.startswith("beam") and b.startswith("beam") for a, b, _ in found)
    # x beam against y beam: 0.1 m x 0.125 m in plan, over the beam's depth below the slab
    drop = spec.beam.depth - spec.slab_thickness
    assert found[0][2] == pytest.approx(0.1 * 0.125 * drop, rel=1e-6)


@pytest.mark.parametrize("preset", [PRESETS[0], PRESETS[-1]], ids=lambda p: p.stem)
def test_presets_do_not_interpenetrate(preset):
    assert overlaps(build_building(load_config(preset).building_spec())) == []


def test_uvs_in_unit_square_and_constant_texel_density(small_building):
    for c in small_building.components:
        m = c.mesh
        assert m.uvs.min() >= 0.0 and m.uvs.max() <= 1.0, c.name
        tex = m.uvs[m.faces].astype(np.float64) * np.asarray(c.atlas_size, float)
        xyz = m.vertices[m.faces]
        e1, e2 = xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0]
        t1 = e1 / np.linalg.norm(e1, axis=1)[:, None]
        n = np.cross(e1, e2)
        t2 = np.cross(n / np.linalg.norm(n, axis=1)[:, None], t1)
        local = np.stack([np.stack([(e * t1).sum(1), (e * t2).sum(1)], 1) for e in (e1, e2)], 1)
        texel = np.stack([tex[:, 1] - tex[:, 0], tex[:, 2] - tex[:, 0]], 1)
        # the linear map local metres -> texels, per triangle; both singular values = 1/texel
        jac = np.linalg.solve(local, texel)
        sv = np.linalg.svd(jac, compute_uv=False)
        mm_per_texel = 1000.0 / sv
        assert np.allclose(mm_per_texel, c.texel_mm, rtol=TOL.texel_density), c.name


def test_texel_density_follows_the_config(small_spec):
    coarse = build_building(small_spec, texel_mm=8.0)
    fine = build_building(small_spec, texel_mm=2.0)
    for a, b in zip(coarse.components, fine.components, strict=True):
        assert (a.texel_mm, b.texel_mm) == (8.0, 2.0)
        big = max(a.charts, key=lambda c: c.size[0] * c.size[1])
        if big.size[0] * 1000 / 8.0 > 50:  # large faces: the atlas grows about 4x per side
            assert 3.0 < b.atlas_size[0] / a.atlas_size[0] < 5.0
            assert (
                9.0 < (b.atlas_size[0] * b.atlas_size[1]) / (a.atlas_size[0] * a.atlas_size[1]) < 25
            )


def test_charts_do_not_overlap_in_the_atlas(small_building):
    for c in small_building.components:
        boxes = []
        for ch in c.charts:
            w, h = (np.ceil(np.asarray(ch.size) * 1000 / c.texel_mm - 1e-6)).astype(int)
            boxes.append((ch.offset[0], ch.offset[1], ch.offset[0] + w, ch.offset[1] + h))
        for i, a in enumerate(boxes):
            assert a[2] <= c.atlas_size[0] and a[3] <= c.atlas_size[1]
            for b in boxes[i + 1 :]:
                assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], c.name


def test_wall_panel_frame_is_the_exterior_face_seen_from_outside(small_spec, small_building):
    # south facade, ground story, bay 0: left column face at x = 0.2, exterior face at
    # y = -thickness/2, floor at z = 0; clear span 4.0 - 0.4, clear height 3.4 - beam depth
    wall = next(c for c in small_building.components if c.name == "wall/south/s1/b0")
    p = wall.panel
    t = small_spec.infill.thickness
    assert np.allclose(p.origin, (0.2, -t / 2, 0.0))
    assert np.allclose(p.u, (1, 0, 0)) and np.allclose(p.v, (0, 0, 1))
    assert p.width == pytest.approx(3.6) and p.height == pytest.approx(3.4 - small_spec.beam.depth)
    # north facade seen from outside runs towards -x: its bay 2 (grid order) is on the left
    north = next(c for c in small_building.components if c.name == "wall/north/s1/b2")
    assert np.allclose(north.panel.u, (-1, 0, 0))
    assert north.panel.origin[0] == pytest.approx(12.0 - 0.2)


def test_panel_coordinates_map_to_the_mesh_uvs(small_building):
    for wall in small_building.of_class(C.WALL):
        p = wall.panel
        chart = next(ch for ch in wall.charts if ch.name == p.chart)
        ci = wall.charts.index(chart)
        tri = wall.mesh.faces[wall.mesh.face_chart == ci].reshape(-1)
        rel = wall.mesh.vertices[tri] - np.asarray(p.origin)
        ab = np.stack([rel @ np.asarray(p.u), rel @ np.asarray(p.v)], 1)
        assert np.allclose(rel @ np.cross(p.u, p.v), 0, atol=1e-9)  # on the face plane
        assert ab.min() >= -1e-9 and (ab.max(0) <= (p.width + 1e-9, p.height + 1e-9)).all()
        expect = (np.asarray(chart.offset) + ab * 1000.0 / wall.texel_mm) / wall.atlas_size
        assert np.allclose(wall.mesh.uvs[tri], expect, atol=1e-6)


def test_same_spec_same_geometry(small_spec, small_building):
    again = build_building(small_spec)
    for a, b in zip(small_building.components, again.components, strict=True):
        assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
        assert np.array_equal(a.mesh.uvs, b.mesh.uvs)


def test_outward_panels_of_railings_and_parapets(small_building):
    for c in small_building.components:
        if c.cls in (C.RAILING, C.PARAPET):
            assert np.allclose(np.cross(c.panel.u, c.panel.v), OUTWARD[c.facade]), c.name
        if c.cls in (C.SLAB, C.BALCONY):
            assert np.allclose(np.cross(c.panel.u, c.panel.v), (0, 0, 1)), c.name

"""Columns and beams: FE fields from the walls they confine, bar layout, exposed rebar."""

from dataclasses import replace

import numpy as np
import pytest

from rastergen.damage.building import (
    Sheet,
    atlas_layer,
    damage_building,
    damage_members,
    damage_table,
    damage_walls,
)
from rastergen.damage.members import (
    chart_shape,
    chart_steel,
    member_drift,
    member_fields,
    member_section,
    sheet_fields,
)
from rastergen.geometry import build_building
from rastergen.labels import ComponentClass
from rastergen.seeding import Seeds
from rastergen.spec import BuildingSpec
from rastergen.spec.damage import DamageOptions
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls
from rastergen.structure.sections import BAR_DIAMETERS, bar_row, reinforce, tie_diameter

C = ComponentClass
TEXEL_MM = 10.0
SPEC = BuildingSpec.model_validate(
    {
        "stories": 2,
        "story_heights": 3.0,
        "bays_x": 2,
        "bay_widths_x": 4.0,
        "bays_y": 2,
        "bay_widths_y": 3.5,
        "column": {"width_x": 0.4, "width_y": 0.35},
    }
)
DRIFTS = {"x": [0.02, 0.012], "y": [0.015, 0.01]}


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    opts = LocalOptions(
        mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=str(tmp_path_factory.mktemp("cache"))
    )
    building = build_building(SPEC, texel_mm=TEXEL_MM)
    return building, analyse_walls(SPEC, opts)


def _comp(building, name):
    return next(c for c in building.components if c.name == name)


# -- bars ---------------------------------------------------------------------------


@pytest.mark.parametrize("area_cm2,width", [(5.0, 0.4), (13.2, 0.4), (11.0, 0.25), (60.0, 0.3)])
def test_bar_rows_carry_the_area_with_room_between_bars(area_cm2, width):
    area = area_cm2 * 1e-4
    row = bar_row(area, width, 0.04)
    assert row.count >= 2 and row.diameter in BAR_DIAMETERS
    assert row.area >= area - 1e-12
    clear = (width - 0.08) / (row.count - 1) - row.diameter
    if row.diameter < BAR_DIAMETERS[-1]:
        assert clear >= max(0.025, row.diameter) - 1e-12
    pos = row.positions
    assert pos[0] == pytest.approx(0.04) and pos[-1] == pytest.approx(width - 0.04)


def test_ties_carry_eq_6_area():
    r = reinforce(0.45, 0.25, 0.04, 41.36, 420.0)
    d = tie_diameter(r.tie_area)
    assert 2 * np.pi * d**2 / 4 >= r.tie_area


def test_column_section_has_a_bar_at_every_corner_and_rows_at_the_cover(setup):
    building, _ = setup
    col = _comp(building, "column/s1/x1y0")
    sec = member_section(building, col)
    pts = {(round(p1, 4), round(p2, 4)) for p1, p2, _ in sec.bars}
    c, w1, w2 = SPEC.cover, SPEC.column.width_x, SPEC.column.width_y
    for corner in ((c, c), (w1 - c, c), (c, w2 - c), (w1 - c, w2 - c)):
        assert (round(corner[0], 4), round(corner[1], 4)) in pts
    for p1, p2, d in sec.bars:  # every bar on the perimeter ring at the cover
        assert min(abs(p1 - c), abs(p1 - (w1 - c)), abs(p2 - c), abs(p2 - (w2 - c))) < 1e-6
        assert d in BAR_DIAMETERS
    row = bar_row(
        reinforce(w2, w1, c, SPEC.concrete.fc_mpa, SPEC.steel.fy_mpa).area_per_face, w1, c
    )
    assert sum(abs(p2 - c) < 1e-6 for _, p2, _ in sec.bars) == row.count


def _steel_by_ray(sec, chart, shape, texel_m):
    """Reference: each texel's world point against each bar's 3D axis line."""
    h, w = shape
    a = (np.arange(w) + 0.5) * texel_m
    b = (h - np.arange(h) - 0.5) * texel_m
    n = np.asarray(chart.normal)
    pts = (
        np.asarray(chart.origin)
        + a[None, :, None] * np.asarray(chart.u)
        + b[:, None, None] * np.asarray(chart.v)
    )
    mask = np.zeros(shape, bool)
    for p1, p2, d in sec.bars:
        q = sec.corner + p1 * sec.e1 + p2 * sec.e2  # a point on the bar's axis
        rel = pts - q
        depth = -(rel @ n)  # the bar centre's depth below the face
        along = rel @ sec.axis
        lateral = rel - along[..., None] * sec.axis + depth[..., None] * n
        dist = np.linalg.norm(lateral, axis=-1)
        visible = np.abs(depth - sec.cover) < 1e-4
        mask |= visible & (dist <= max(d / 2, texel_m / 2))
    return mask


@pytest.mark.parametrize(
    "name", ["column/s1/x0y0", "column/s2/x1y1", "beam/s1/x0y0/x", "beam/s1/x1y1/y"]
)
def test_steel_behind_each_face_matches_a_ray_reference(setup, name):
    building, _ = setup
    comp = _comp(building, name)
    sec = member_section(building, comp)
    texel_m = TEXEL_MM / 1000
    seen = 0
    for chart in comp.charts:
        shape = chart_shape(chart, texel_m)
        steel = chart_steel(sec, chart, shape, texel_m)
        ref = _steel_by_ray(sec, chart, shape, texel_m)
        assert not (ref & ~steel.mask).any()  # every bar texel is steel
        # steel that is not a bar is a tie: thin bands across the member axis
        ties = steel.mask & ~ref
        if ties.any():
            seen += 1
        assert (steel.depth_mm[steel.mask] > 0).all()
        assert (steel.depth_mm[steel.mask] <= sec.cover * 1000 + 1e-3).all()
        assert not steel.depth_mm[~steel.mask].any()
    assert seen >= 2  # ties show on the long faces


def test_rebar_is_exposed_steel_inside_deep_spalls(setup):
    building, types = setup
    opts = DamageOptions(rebar_probability=[0, 1, 1, 1])
    dmg = damage_members(building, DRIFTS, types, opts, Seeds(2).child("building", 0))
    exposed = 0
    for d, m, steel in _sheets_and_steel(building, dmg):
        assert not (m.rebar & ~m.spall).any()  # a subset of the spall
        assert not (m.rebar & ~steel.mask).any()  # on bar or tie positions
        assert (m.spall_depth_mm[m.rebar] > steel.depth_mm[m.rebar]).all()
        assert d.params.state > 0 or not m.rebar.any()
        exposed += int(m.rebar.sum())
    assert exposed > 0


def test_without_the_draw_no_spall_reaches_the_steel(setup):
    building, types = setup
    opts = DamageOptions(rebar_probability=[0, 0, 0, 0])
    dmg = damage_members(building, DRIFTS, types, opts, Seeds(2).child("building", 0))
    assert any(s.masks.spall.any() for d in dmg for s in d.sheets)
    for _, m, steel in _sheets_and_steel(building, dmg):
        assert not m.rebar.any()
        both = m.spall & steel.mask
        assert (m.spall_depth_mm[both] < steel.depth_mm[both]).all()


def _sheets_and_steel(building, dmg):
    """(damage, masks, steel behind the sheet) for every sheet of every member."""
    for d in dmg:
        comp = _comp(building, d.name)
        sec = member_section(building, comp)
        charts = {c.name: c for c in comp.charts}
        for s in d.sheets:
            yield d, s.masks, chart_steel(sec, charts[s.chart], s.masks.shape, TEXEL_MM / 1000)


# -- fields -------------------------------------------------------------------------


def test_every_member_gets_fields_and_interior_ones_borrow_them(setup):
    building, types = setup
    fields = member_fields(building, types)
    members = building.of_class(C.COLUMN) + building.of_class(C.BEAM)
    assert set(fields) == {m.name for m in members}
    assert all(fields[m.name] for m in members)
    # a corner column confines a wall on each of its two facades
    normals = {tuple(np.round(f.normal, 6)) for f in fields["column/s1/x0y0"]}
    assert len(normals) == 2
    # the middle column of the south facade confines two south walls (left and right)
    assert len(fields["column/s1/x1y0"]) == 2
    # the interior column x1y1 has no wall; it borrows a perimeter column's fields
    interior = _comp(building, "column/s1/x1y1")
    sheets = sheet_fields(interior, fields[interior.name], 0.01)
    assert max(float(s[2].max()) for s in sheets) > 0


def test_each_perimeter_member_gets_the_fe_region_that_lies_on_it(setup):
    """The centre of every FE member region, placed in the world through its wall's
    panel frame, falls inside the member that receives it (left and right columns are
    not swapped, a beam gets the beam above its own wall)."""
    building, types = setup
    fields = member_fields(building, types)
    walls = building.of_class(C.WALL)
    framed = 0
    for m in building.of_class(C.COLUMN) + building.of_class(C.BEAM):
        lo, hi = m.mesh.vertices.min(axis=0), m.mesh.vertices.max(axis=0)
        on_perimeter = any(
            np.allclose(f.origin, np.asarray(w.panel.origin)) for f in fields[m.name] for w in walls
        )
        if not on_perimeter:
            continue
        framed += 1
        for f in fields[m.name]:
            a0, a1, b0, b1 = f.rect
            top = min(b1, b0 + (hi[2] - lo[2]))  # the FE region reaches the slab top
            p = f.origin + (a0 + a1) / 2 * f.u + (b0 + top) / 2 * f.v
            along = np.abs(np.asarray(f.u)) > 0.5
            assert (p[along] >= lo[along] - 1e-6).all() and (p[along] <= hi[along] + 1e-6).all()
            assert lo[2] - 1e-6 <= p[2] <= hi[2] + 0.5 * SPEC.slab_thickness + 1e-6
    assert framed >= 16


def test_face_parallel_to_the_wall_sees_the_in_plane_field(setup):
    """Texels of a column's outer face sample the FE member region at their own panel
    coordinates: compare with a lookup done by hand in the wall's frame."""
    building, types = setup
    fields = member_fields(building, types)
    comp = _comp(building, "column/s1/x1y0")
    texel_m = TEXEL_MM / 1000
    drift = 0.015
    for f in fields[comp.name]:
        chart = next(c for c in comp.charts if abs(float(np.dot(c.normal, f.normal))) > 0.99)
        shape = chart_shape(chart, texel_m)
        got = f.on_chart(chart, shape, texel_m, drift)
        data = f.data[-1] if drift >= f.drifts[-1] else None
        assert data is not None
        a0, a1, b0, b1 = f.rect
        ny, nx = data.shape[1:]
        rng = np.random.default_rng(0)
        for _ in range(50):
            r, c = int(rng.integers(shape[0])), int(rng.integers(shape[1]))
            p = chart.world_point((c + 0.5) * texel_m, (shape[0] - r - 0.5) * texel_m)
            a, b = np.dot(p - f.origin, f.u), np.dot(p - f.origin, f.v)
            x = np.clip((a - a0) / (a1 - a0) * nx - 0.5, 0, nx - 1)
            y = np.clip((b1 - b) / (b1 - b0) * ny - 0.5, 0, ny - 1)
            i0, j0 = int(np.floor(x)), int(np.floor(y))
            i1, j1 = min(i0 + 1, nx - 1), min(j0 + 1, ny - 1)
            tx, ty = x - i0, y - j0
            q = data[:, j0, i0] * (1 - tx) * (1 - ty) + data[:, j0, i1] * tx * (1 - ty)
            q += data[:, j1, i0] * (1 - tx) * ty + data[:, j1, i1] * tx * ty
            np.testing.assert_allclose(got[:, r, c], q, rtol=2e-3, atol=1e-6)


def test_member_drifts():
    b = build_building(SPEC, texel_mm=50.0)
    col = next(c for c in b.of_class(C.COLUMN) if c.story == 2)
    beam_y = next(c for c in b.of_class(C.BEAM) if c.axis == "y" and c.story == 1)
    assert member_drift(DRIFTS, col) == max(DRIFTS["x"][1], DRIFTS["y"][1])
    assert member_drift(DRIFTS, beam_y) == DRIFTS["y"][0]


# -- the building -------------------------------------------------------------------


def test_atlas_layer_puts_each_sheet_under_its_triangles(setup):
    building, types = setup
    dmg = damage_members(building, DRIFTS, types, DamageOptions(), Seeds(1).child("building", 0))
    d = next(x for x in dmg if x.name == "beam/s1/x0y0/x")
    comp = _comp(building, d.name)
    # a layer that marks the principal sheet only
    sheets = []
    for k, s in enumerate(d.sheets):
        mark = np.full(s.masks.shape, k == 0)
        sheets.append(Sheet(s.chart, s.offset, replace(s.masks, crack=mark)))
    fake = replace(d, sheets=tuple(sheets))
    layer = atlas_layer(comp, fake, "crack")
    w, h = comp.atlas_size
    principal = next(i for i, c in enumerate(comp.charts) if c.name == comp.panel.chart)
    tri_uv = comp.mesh.uvs[comp.mesh.faces].mean(axis=1)  # triangle centroids
    cols = np.floor(tri_uv[:, 0] * w).astype(int)
    rows = np.floor(tri_uv[:, 1] * h).astype(int)
    on = layer[rows, cols]
    assert on[comp.mesh.face_chart == principal].all()
    assert not on[comp.mesh.face_chart != principal].any()


def test_building_table_lists_walls_columns_and_beams(setup):
    building, types = setup
    dmg = damage_building(building, DRIFTS, types, DamageOptions(), Seeds(6).child("building", 0))
    rows = damage_table(dmg)
    classes = {r["class"] for r in rows}
    assert classes == {"wall", "column", "beam"}
    n = sum(len(building.of_class(c)) for c in (C.WALL, C.COLUMN, C.BEAM))
    assert len(rows) == n
    for r in rows:
        assert 0 <= r["rebar_share"] <= r["spall_share"] <= 1
    again = damage_building(building, DRIFTS, types, DamageOptions(), Seeds(6).child("building", 0))
    assert damage_table(again) == rows
    # each component draws from its own stream: the walls alone are the same walls
    walls = damage_walls(building, DRIFTS, types, DamageOptions(), Seeds(6).child("building", 0))
    assert damage_table(walls) == rows[: len(walls)]
    serial = damage_building(
        building, DRIFTS, types, DamageOptions(), Seeds(6).child("building", 0), workers=1
    )
    for x, y in zip(dmg, serial, strict=True):  # threads do not change a texel
        for s, t in zip(x.sheets, y.sheets, strict=True):
            assert np.array_equal(s.masks.crack, t.masks.crack)
            assert np.array_equal(s.masks.spall_depth_mm, t.masks.spall_depth_mm)

"""Procedural materials: value ranges, determinism, and texel-level agreement between
the damage labels and the appearance."""

import cv2
import numpy as np
import pytest

from rastergen.damage.building import atlas_layer, damage_building
from rastergen.geometry import build_building
from rastergen.labels import DAMAGE, ComponentClass
from rastergen.materials import textures as tx
from rastergen.materials.compose import building_look, component_textures
from rastergen.materials.cracks import crack_at
from rastergen.seeding import Seeds
from rastergen.spec import BuildingSpec
from rastergen.spec.damage import DamageOptions
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls

C = ComponentClass
CRACK, SPALL, REBAR = (DAMAGE.by_name(n).id for n in ("crack", "spall", "rebar"))
SPEC = BuildingSpec.model_validate(
    {
        "stories": 2,
        "story_heights": 3.0,
        "bays_x": 1,
        "bay_widths_x": 4.0,
        "bays_y": 1,
        "bay_widths_y": 3.5,
        "finish": {"frame_paint": "#b0b4b8"},
    }
)
DRIFTS = {"x": [0.02, 0.012], "y": [0.015, 0.01]}
SEEDS = Seeds(11).child("building", 0)


@pytest.fixture(scope="module")
def damaged(tmp_path_factory):
    opts = LocalOptions(
        mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=str(tmp_path_factory.mktemp("cache"))
    )
    building = build_building(SPEC, texel_mm=10.0)
    types = analyse_walls(SPEC, opts)
    dmg = damage_building(
        building, DRIFTS, types, DamageOptions(rebar_probability=[0, 1, 1, 1]), SEEDS
    )
    return building, {d.name: d for d in dmg}


def _lum(rgb):
    return rgb @ np.array([0.2126, 0.7152, 0.0722], np.float32)


def _angle_deg(n1, n2):
    return np.degrees(np.arccos(np.clip((n1 * n2).sum(-1), -1, 1)))


@pytest.mark.parametrize("cls", [C.WALL, C.COLUMN, C.BEAM])
def test_labels_and_appearance_agree_texel_for_texel(damaged, cls):
    building, dmg = damaged
    look = building_look(building, SEEDS)
    comps = [c for c in building.of_class(cls) if dmg[c.name].share("spall") > 0]
    assert comps
    for comp in comps[:4]:
        got = component_textures(building, comp, look, SEEDS, dmg[comp.name])
        clean = component_textures(building, comp, look, SEEDS, None)
        lab = got.damage
        spall, none = lab == SPALL, lab == 0
        assert not (lab == CRACK).any()  # cracks are a distance field, not texels
        # the crack field follows the crack mask: every mask texel is within reach of
        # its centre line, every point the field calls crack lies on a mask texel or
        # beside one
        mask = atlas_layer(comp, dmg[comp.name], "crack")
        line = atlas_layer(comp, dmg[comp.name], "crack_line")
        assert not (line & ~mask).any() and (mask.any() == line.any())
        assert spall.any() or mask.any()
        if mask.any():
            cm = got.crack
            h, w = mask.shape
            rows, cols = np.nonzero(mask)
            uv = np.stack([(cols + 0.5) / w, (rows + 0.5) / h], -1)
            _, d = crack_at(cm, uv)
            k = max(1, int(np.ceil(dmg[comp.name].params.crack_width_mm / comp.texel_mm)))
            assert np.median(d) < 0.5 and d.max() < k / 2 + 1.5
            rng = np.random.default_rng(0)
            pts = rng.uniform(0, 1, (200_000, 2))
            inside, _ = crack_at(cm, pts)
            texel = np.floor(pts[inside] * (w, h)).astype(int)
            near = cv2.dilate(mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
            assert inside.any() and near[texel[:, 1], texel[:, 0]].all()
        # spall: below the finish surface, and rough
        if spall.any():
            assert (got.layer.height_mm[spall] < clean.layer.height_mm[spall]).all()
            assert (got.layer.roughness[spall] > 0.9).all()
        # nowhere else: an unlabelled texel is the undamaged texel
        assert np.array_equal(got.layer.base[none], clean.layer.base[none])
        assert np.array_equal(got.layer.height_mm[none], clean.layer.height_mm[none])
        assert np.array_equal(got.normal[none], clean.normal[none])


def test_rebar_texels_show_rusty_steel_only_inside_spalls(damaged):
    building, dmg = damaged
    look = building_look(building, SEEDS)
    members = [c for c in building.components if c.cls in (C.COLUMN, C.BEAM)]
    found = 0
    for comp in members:
        d = dmg[comp.name]
        if d.share("rebar") == 0:
            continue
        got = component_textures(building, comp, look, SEEDS, d)
        rebar = got.damage == REBAR
        assert rebar.any()
        assert (got.layer.metallic[rebar] > 0.4).all()
        r, g, b = got.layer.base[rebar].T
        assert (r > g).all() and (g > b).all()  # rust: red-brown
        assert not (got.layer.metallic[got.damage != REBAR] > 0).any()
        found += 1
    assert found


def test_maps_are_valid_and_seeded(damaged):
    building, dmg = damaged
    look = building_look(building, SEEDS)
    for comp in building.components:
        if comp.cls not in (C.WALL, C.COLUMN, C.SLAB, C.WINDOW_PANE, C.DOOR, C.RAILING):
            continue
        t = component_textures(building, comp, look, SEEDS, dmg.get(comp.name))
        L = t.layer
        assert L.base.min() >= 0 and L.base.max() <= 1
        assert L.roughness.min() >= 0 and L.roughness.max() <= 1
        assert L.metallic.min() >= 0 and L.metallic.max() <= 1
        np.testing.assert_allclose(np.linalg.norm(t.normal, axis=-1), 1, atol=1e-5)
        assert (t.normal[..., 2] > 0).all()  # tangent space: out of the surface
        again = component_textures(building, comp, look, SEEDS, dmg.get(comp.name))
        assert np.array_equal(t.layer.base, again.layer.base)
        assert np.array_equal(t.normal, again.normal)
        maps = t.scene_maps()
        assert maps["base_color_map"].dtype == np.uint8
        assert np.array_equal(maps["damage_map"][::-1], t.damage)
    wall = building.of_class(C.WALL)[0]
    other = component_textures(building, wall, look, Seeds(12).child("building", 0), dmg[wall.name])
    same = component_textures(building, wall, look, SEEDS, dmg[wall.name])
    assert not np.array_equal(other.layer.base, same.layer.base)


def test_running_bond_has_the_spec_brick_and_joint():
    building = build_building(SPEC, texel_mm=2.0)
    wall = building.of_class(C.WALL)[0]
    s = tx.surface(wall)
    brick = SPEC.infill.brick
    L, H, j = brick.length * 1000, brick.height * 1000, brick.mortar * 1000
    layer = tx.masonry(
        s, np.full(3, 0.4, np.float32), np.full(3, 0.2, np.float32), (L, H), j, Seeds(1).rng()
    )
    mortar = layer.height_mm < -3.5
    inside = s.chart >= 0
    expected = 1 - L * H / ((L + j) * (H + j))
    assert mortar[inside].mean() == pytest.approx(expected, abs=0.02)
    # courses every H + j along b: mortar rows repeat with that period on the exterior face
    k = next(i for i, c in enumerate(wall.charts) if c.name == wall.panel.chart)
    col = np.where((s.chart == k).any(axis=0))[0][5]
    rows = np.where((s.chart[:, col] == k) & mortar[:, col])[0]
    starts = rows[np.r_[True, np.diff(rows) > 1]]
    period = np.median(np.diff(starts)) * 2.0  # texels of 2 mm
    assert period == pytest.approx(H + j, abs=2.0)


def _wall_with_spalls(damaged):
    building, dmg = damaged
    wall = max((d for d in dmg.values() if d.cls == "wall"), key=lambda d: d.share("spall"))
    return building, dmg, next(c for c in building.components if c.name == wall.name), wall


def test_a_spall_shows_a_broken_finish_rim_and_a_shaded_cavity(damaged):
    """The rim (``Masks.spall_rim``) is raw plaster, lighter than the cavity and close to
    the plaster's colour, with a dark line where it meets the intact finish; the cavity
    darkens with depth."""
    building, _, comp, wall = _wall_with_spalls(damaged)
    look = building_look(building, SEEDS)
    got = component_textures(building, comp, look, SEEDS, wall)
    spall = atlas_layer(comp, wall, "spall")
    rim = atlas_layer(comp, wall, "spall_rim")
    depth = atlas_layer(comp, wall, "spall_depth_mm")
    assert rim.any() and (rim & ~spall).sum() == 0
    cavity = spall & ~rim
    lum = _lum(got.layer.base)
    edge = rim & ~(cv2.erode(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    inner = rim & ~edge
    assert edge.any() and inner.any()
    assert np.median(lum[inner]) > 1.5 * np.median(lum[cavity])  # raw plaster, light
    assert np.median(lum[edge]) < 0.7 * np.median(lum[inner])  # the step's dark edge
    plaster = float(_lum(look.plaster))
    assert np.median(lum[inner]) == pytest.approx(plaster * 1.12, rel=0.15)
    # deeper is darker: the deepest third of the cavity against its shallowest third
    lo, hi = np.quantile(depth[cavity], [1 / 3, 2 / 3])
    assert lum[cavity & (depth >= hi)].mean() < 0.9 * lum[cavity & (depth <= lo)].mean()


def test_masonry_spalls_show_mortar_joints_in_mortar_colour(damaged):
    building, _, comp, wall = _wall_with_spalls(damaged)
    look = building_look(building, SEEDS)
    got = component_textures(building, comp, look, SEEDS, wall)
    cavity = atlas_layer(comp, wall, "spall") & ~atlas_layer(comp, wall, "spall_rim")
    s = tx.surface(comp)
    (L, H), j = look.brick_mm, look.joint_mm
    row = s.b_mm // (H + j)
    la = (s.a_mm + (row % 2) * (L + j) / 2) % (L + j)
    joint = ((la > L) | (s.b_mm % (H + j) > H)) & (s.chart >= 0)
    mortar, brick = cavity & joint, cavity & ~joint
    assert mortar.sum() > 20 and brick.sum() > 20
    rgb = got.layer.base
    m = rgb[mortar].mean(axis=0)
    cosine = m @ look.mortar / (np.linalg.norm(m) * np.linalg.norm(look.mortar))
    assert cosine > 0.995  # the mortar's grey, not the paint's or the brick's hue
    paint_cosine = m @ look.paint / (np.linalg.norm(m) * np.linalg.norm(look.paint))
    assert paint_cosine < cosine
    assert _lum(m) < 0.6 * _lum(look.paint)  # broken mortar reads darker than the paint
    r, g, _ = rgb[brick].mean(axis=0)
    assert r > 1.8 * g  # bricks in brick colour


@pytest.mark.gl
def test_a_spall_steps_from_the_finish_ledge_into_its_cavity(damaged, renderer):
    """The relief has a shallow ledge at the rim (``LEDGE_MM`` behind the face) before
    the cavity drops; seen head-on, the depth pass shows both levels."""
    from rastergen.cameras import camera_from_sensor, look_at
    from rastergen.damage.masks import LEDGE_MM
    from rastergen.materials.compose import textured_meshes
    from rastergen.scene import building_scene

    building, dmg, comp, wall = _wall_with_spalls(damaged)
    scene = building_scene(building, textured_meshes(building, SEEDS, list(dmg.values())))
    p = comp.panel
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    n = np.cross(u, v)
    m = wall.masks
    inner = cv2.distanceTransform(m.spall.astype(np.uint8), cv2.DIST_L2, 3)
    r, c = np.unravel_index(np.argmax(inner), inner.shape)
    t_m = comp.texel_mm / 1000
    spot = o + u * (c + 0.5) * t_m + v * (m.shape[0] - r - 0.5) * t_m
    R, t = look_at(spot + n * 1.0, spot)
    cam = camera_from_sensor("dji_phantom3", 160, 120, R, t)
    f = renderer.render(scene, cam)
    origin, rays = cam.rays()
    plane = (n @ (o - origin)) / (rays @ n) * (rays @ cam.R[2])
    on = (f["instance"] == comp.instance_id) & (f["damage"] == SPALL)
    behind = ((f["depth"] - plane) * 1000)[on]
    assert on.sum() > 200
    ledge = np.abs(behind - LEDGE_MM) < 0.5
    assert ledge.mean() > 0.05 and (behind > LEDGE_MM + 4).mean() > 0.3
    assert (behind > 1.0).all()  # nowhere the face: the spall is a hole down to its ledge


def test_coarser_texture_covers_the_same_charts():
    building = build_building(SPEC, texel_mm=10.0)
    slab = building.of_class(C.SLAB)[0]
    fine, coarse = tx.surface(slab), tx.surface(slab, 4)
    assert coarse.shape == (-(-fine.shape[0] // 4), -(-fine.shape[1] // 4))
    assert coarse.texel_mm == 40.0
    # the coarse texel's chart coordinates are those of the fine texels it covers
    r, c = np.argwhere(coarse.chart >= 0)[len(np.argwhere(coarse.chart >= 0)) // 2]
    block = fine.a_mm[4 * r : 4 * r + 4, 4 * c : 4 * c + 4]
    assert coarse.a_mm[r, c] == pytest.approx(block.mean(), abs=1e-3)


@pytest.mark.gl
def test_a_rendered_damaged_panel_shows_what_its_labels_say(damaged, renderer):
    import cv2

    from rastergen.cameras import camera_from_sensor, look_at
    from rastergen.materials.compose import textured_meshes
    from rastergen.scene import building_scene

    building, dmg = damaged
    scene = building_scene(building, textured_meshes(building, SEEDS, list(dmg.values())))

    def close_up(name, distance):
        comp = next(c for c in building.components if c.name == name)
        p = comp.panel
        o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
        centre = o + u * p.width / 2 + v * p.height / 2
        R, t = look_at(centre + np.cross(u, v) * distance, centre)
        return renderer.render(scene, camera_from_sensor("dji_phantom3", 320, 240, R, t))

    wall = max((d for d in dmg.values() if d.cls == "wall"), key=lambda d: d.share("crack"))
    f = close_up(wall.name, 1.6)
    lum = _lum(f["rgb"].astype(np.float32))
    crack = f["damage"] == CRACK
    assert crack.sum() > 20
    ring = cv2.dilate(crack.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    ring &= (f["damage"] == 0) & (f["component_class"] == int(C.WALL))
    assert lum[crack].mean() < 0.85 * lum[ring].mean()  # cracks read darker

    # a member face with exposed steel: look at its steel from 0.6 m
    member = max((d for d in dmg.values() if d.cls != "wall"), key=lambda d: d.masks.rebar.mean())
    assert member.masks.rebar.any()
    comp = next(c for c in building.components if c.name == member.name)
    p, m = comp.panel, member.masks
    rows, cols = np.nonzero(m.rebar)
    k = len(rows) // 2
    t_m = comp.texel_mm / 1000
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    spot = o + u * (cols[k] + 0.5) * t_m + v * (m.shape[0] - rows[k] - 0.5) * t_m
    R, t = look_at(spot + np.cross(u, v) * 0.6, spot)
    f = renderer.render(scene, camera_from_sensor("dji_phantom3", 320, 240, R, t))
    rebar = f["damage"] == REBAR
    spall = f["damage"] == SPALL
    assert rebar.sum() > 5 and spall.sum() > 5
    rgb = f["rgb"].astype(np.float32)
    r, g, b = rgb[rebar].mean(axis=0)
    assert r > g > b  # rust-coloured steel where the label says rebar
    sr, _, sb = rgb[spall].mean(axis=0)
    assert (r - b) / max(r, 1) > (sr - sb) / max(sr, 1)  # redder than the broken concrete
    # the steel is round: cylinder geometry, its normals turning away from the face's
    tilt = np.degrees(np.arccos(np.clip(f["normals"][rebar] @ np.cross(u, v), -1, 1)))
    assert (tilt > 20).sum() > 5


def test_openings_get_their_own_materials():
    data = SPEC.model_dump()
    data["openings"]["south"] = {
        "typical": {"kind": "window", "width": 1.2, "height": 1.2, "sill": 0.9},
        "ground": {"kind": "door", "width": 1.0, "height": 2.1, "sill": 0.0},
    }
    building = build_building(BuildingSpec.model_validate(data), texel_mm=10.0)
    look = building_look(building, SEEDS)
    by_class = {}
    for comp in building.components:
        if comp.cls in (C.WINDOW_PANE, C.WINDOW_FRAME, C.DOOR) and comp.cls not in by_class:
            by_class[comp.cls] = component_textures(building, comp, look, SEEDS)
    assert set(by_class) == {C.WINDOW_PANE, C.WINDOW_FRAME, C.DOOR}
    glass = by_class[C.WINDOW_PANE].layer
    assert _lum(glass.base).mean() < 0.05  # dark: nothing behind it is modelled
    wood = by_class[C.DOOR].layer
    assert wood.base.std(axis=(0, 1)).max() > 0.005  # grain
    for t in by_class.values():
        assert not t.damage.any()  # no damage model: no damage labels


@pytest.mark.gl
def test_spalls_are_holes_whose_floor_the_depth_pass_sees(damaged, renderer):
    from rastergen.cameras import camera_from_sensor, look_at
    from rastergen.materials.compose import textured_meshes
    from rastergen.materials.relief import spall_relief
    from rastergen.scene import building_scene

    building, dmg = damaged
    scene = building_scene(building, textured_meshes(building, SEEDS, list(dmg.values())))
    wall = max((d for d in dmg.values() if d.cls == "wall"), key=lambda d: d.share("spall"))
    comp = next(c for c in building.components if c.name == wall.name)
    relief = spall_relief(comp, wall)
    assert relief is not None and len(relief[3]) > 0
    names = {m.name for m in scene.meshes}
    assert f"{wall.name}/relief" in names
    p = comp.panel
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    n = np.cross(u, v)
    centre = o + u * p.width / 2 + v * p.height / 2
    R, t = look_at(centre + n * 2.0 + u * 0.8, centre)  # oblique
    cam = camera_from_sensor("dji_phantom3", 320, 240, R, t)
    f = renderer.render(scene, cam)
    # depth of the wall's plane along each pixel's ray (an analytic reference)
    origin, rays = cam.rays()
    distance = (n @ (o - origin)) / (rays @ n)
    plane = distance * (rays @ cam.R[2])  # z along the optical axis
    # the wall's exterior face and what shows through its holes (not its reveals)
    on_wall = (f["instance"] == comp.instance_id) & (f["normals"] @ n > 0.99)
    spall = on_wall & (f["damage"] == SPALL)
    intact = on_wall & (f["damage"] == 0)
    assert spall.sum() > 50 and intact.sum() > 50
    behind = (f["depth"] - plane) * 1000  # mm behind the plane
    assert np.abs(behind[intact]).max() < 0.5  # the face where it is not spalled
    assert (behind[spall] > 1.0).all()  # the floor of the hole, behind the face
    assert np.median(behind[spall]) > 5.0
    # no relief without damage: the same wall undamaged has none
    plain = building_scene(
        building, textured_meshes(building, SEEDS, [d for d in dmg.values() if d.name != wall.name])
    )
    assert f"{wall.name}/relief" not in {m.name for m in plain.meshes}


def test_cylinders_face_outward():
    from rastergen.core.primitives import cylinder

    a, b = np.array([0.1, 0.2, 0.3]), np.array([0.4, -0.2, 1.3])
    v, n, f = cylinder(a, b, 0.01, sides=8)
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    geo = np.cross(p1 - p0, p2 - p0)  # counter-clockwise seen from outside: outward
    centroid = (p0 + p1 + p2) / 3
    length = np.linalg.norm(b - a)
    k = (b - a) / length
    along = (centroid - a) @ k
    radial = centroid - a - along[:, None] * k
    # outward: away from the axis on the sides, along the axis away from the caps' middle
    at_a, at_b = np.abs(along) < 1e-9, np.abs(along - length) < 1e-9
    out = np.where(at_a[:, None], -k, np.where(at_b[:, None], k, radial))
    assert at_a.sum() == at_b.sum() == 8
    assert ((geo * out).sum(1) > 0).all()
    assert ((geo * n[f].sum(1)).sum(1) > 0).all()  # vertex normals agree with the winding
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-9)


def test_rebar_cylinders_lie_on_the_bar_layout_inside_the_member(damaged):
    from rastergen.damage.members import member_section
    from rastergen.materials.relief import rebar_geometry

    building, dmg = damaged
    found = 0
    for comp in building.components:
        if comp.cls not in (C.COLUMN, C.BEAM):
            continue
        d = dmg[comp.name]
        geo = rebar_geometry(building, comp, d)
        if not d.share("rebar"):
            assert geo is None
            continue
        assert geo is not None
        found += 1
        v, _, _ = geo
        lo, hi = comp.mesh.vertices.min(0), comp.mesh.vertices.max(0)
        assert (v >= lo - 1e-6).all() and (v <= hi + 1e-6).all()  # inside the member
        sec = member_section(building, comp)
        rel = v - sec.corner
        p1, p2 = rel @ sec.e1, rel @ sec.e2
        # every vertex within a bar's radius of a bar axis, or on a tie hoop
        near_bar = np.zeros(len(v), bool)
        for q1, q2, db in sec.bars:
            near_bar |= np.hypot(p1 - q1, p2 - q2) <= db / 2 + 1e-6
        d_t = sec.tie_diameter
        d_b = max(b[2] for b in sec.bars)
        ring = sec.cover - d_b / 2 - d_t / 2
        edge = np.minimum.reduce([p1, sec.w1 - p1, p2, sec.w2 - p2])
        on_tie = np.abs(edge - ring) <= d_t / 2 + 1e-6
        assert (near_bar | on_tie).all()
    assert found

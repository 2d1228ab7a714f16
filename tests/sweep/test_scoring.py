"""Sweep scoring against closed forms and hand-placed views (independent references).

GSD against D / f and D / (f cos t); coverage of a wall by views whose footprints are
known analytically; crack recall on cracks of known widths from a distance where 2 mm
spans 2.5 px; the inspectable surface of a hollow building excludes its inside.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.render.occlusion import OcclusionPass
from rastergen.scene import Scene
from rastergen.sweep.metrics import plan_metrics
from rastergen.sweep.score import (
    PlanAccumulator,
    Scorer,
    exterior_only,
    gsd_mm,
    mark_exterior,
    overlap,
    overlaps,
)
from rastergen.sweep.surface import FACADES, sample_surface

SOUTH = FACADES.index("south")


def test_gsd_of_a_camera_facing_a_wall_is_distance_over_focal_length(facing_camera):
    d, f = 7.0, 1400.0
    cam = facing_camera(0.0, 0.0, d, 1920, 1080, f)
    xs, zs = np.meshgrid(np.linspace(-2.4, 2.4, 7), np.linspace(-1.3, 1.3, 5))
    pts = np.column_stack([xs.ravel(), np.zeros(xs.size), zs.ravel()])
    normals = np.tile([0.0, -1.0, 0.0], (len(pts), 1))
    # the footprint of every pixel of a fronto-parallel wall is D/f square, also off-axis
    assert gsd_mm(cam, pts, normals) == pytest.approx(d / f * 1000, rel=1e-9)


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 45.0, 70.0])
def test_gsd_at_incidence_t_is_distance_over_focal_length_cos_t(tilt_deg):
    d, f = 5.0, 1000.0
    t = math.radians(tilt_deg)
    eye = np.array([d * math.sin(t), -d * math.cos(t), 1.0])  # axis meets (0, 0, 1) at t
    R, tr = look_at(eye, [0.0, 0.0, 1.0])
    cam = Camera(np.array([[f, 0, 639.5], [0, f, 359.5], [0, 0, 1]]), 1280, 720, R, tr)
    g = gsd_mm(cam, np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, -1.0, 0.0]]))
    assert g[0] == pytest.approx(d / (f * math.cos(t)) * 1000, rel=1e-9)


@pytest.fixture(scope="module")
def wall(box_mesh):
    """A 4 m x 3 m wall (0.2 m thick) with its south face on y = 0."""
    mesh = box_mesh("wall/south/s1/b0", (0.0, 0.0, 0.0), (4.0, 0.2, 3.0), 1)
    return Scene((mesh,))


def _score(renderer, scene, cams, width, k=2, gsd_target=10.0, max_incidence_deg=89.0):
    surface = exterior_only(mark_exterior(renderer, scene, sample_surface(scene.meshes, 0.02)))
    meshes = [m for m in scene.meshes if not m.inside_spall]
    scorer = Scorer(OcclusionPass.of_meshes(renderer, meshes), surface, width)
    cos_limit = math.cos(math.radians(max_incidence_deg))
    acc = PlanAccumulator(len(surface), len(surface.crack_width_mm), gsd_target, cos_limit)
    for c in cams:
        acc.add(scorer.see(c))
    return surface, acc, plan_metrics(surface, acc, k, 2.0, 3.0)


@pytest.mark.gl
def test_two_views_each_covering_half_a_wall_cover_all_of_it(renderer, wall, facing_camera):
    # footprint D * w / f = 3 * 200 / 300 = 2 m wide, 4 m high: exactly one half each
    left, right = (facing_camera(x, 1.5, 3.0, 200, 400, 300.0) for x in (1.0, 3.0))
    for cams, expect in (([left], 0.5), ([right], 0.5), ([left, right], 1.0)):
        surface, acc, m = _score(renderer, wall, cams, 200)
        assert m["coverage_seen_south"] == pytest.approx(expect, abs=0.01)
        assert m["coverage_multi_south"] == pytest.approx(0.0, abs=0.01)
    # every seen south point at GSD 3 m / 300 px = 10 mm
    south = surface.facade == SOUTH
    assert acc.best_gsd[south & (acc.seen > 0)] == pytest.approx(10.0, rel=1e-6)


@pytest.mark.gl
def test_a_view_overlapping_another_by_a_quarter_gives_that_multi_view_share(
    renderer, wall, facing_camera
):
    # two 2 m footprints 1.5 m apart: 0.5 m of a 4 m wall (12.5 %) in both
    a, b = (facing_camera(x, 1.5, 3.0, 200, 400, 300.0) for x in (1.0, 2.5))
    _surface, acc, m = _score(renderer, wall, [a, b], 200)
    assert m["coverage_seen_south"] == pytest.approx(3.5 / 4, abs=0.01)
    assert m["coverage_multi_south"] == pytest.approx(0.5 / 4, abs=0.01)
    assert m["coverage_gsd_south"] == pytest.approx(3.5 / 4, abs=0.01)
    # the overlap of the images by reprojecting depth: a quarter of a's wall in b
    seen = acc.views
    assert overlap(seen[0], seen[1]) == pytest.approx(0.25, abs=0.02)
    front, side = overlaps(seen)
    assert front == pytest.approx(0.25, abs=0.02) and math.isnan(side)


@pytest.mark.gl
def test_gsd_and_incidence_limits_decide_the_coverage_at_target(renderer, wall, facing_camera):
    cam = facing_camera(2.0, 1.5, 3.0, 400, 400, 300.0)  # 10 mm/px over the whole face
    _, _, fine = _score(renderer, wall, [cam], 400, gsd_target=10.5)
    _, _, coarse = _score(renderer, wall, [cam], 400, gsd_target=9.5)
    assert fine["coverage_gsd_south"] == pytest.approx(1.0, abs=0.01)
    assert coarse["coverage_gsd_south"] == 0.0 and coarse["coverage_seen_south"] > 0.99
    # from 50 deg off the normal: seen, at target only with a limit above 50 deg
    eye = np.array([2.0 + 8 * math.sin(math.radians(50)), -8 * math.cos(math.radians(50)), 1.5])
    R, t = look_at(eye, [2.0, 0.0, 1.5])
    oblique = Camera(np.array([[300.0, 0, 199.5], [0, 300.0, 199.5], [0, 0, 1]]), 400, 400, R, t)
    _, _acc, strict = _score(renderer, wall, [oblique], 400, 2, 1000.0, 30.0)
    _, _, loose = _score(renderer, wall, [oblique], 400, 2, 1000.0, 75.0)
    assert strict["coverage_seen_south"] > 0.9 and strict["coverage_gsd_south"] == 0.0
    assert loose["coverage_gsd_south"] == pytest.approx(strict["coverage_seen_south"])


@pytest.mark.gl
def test_crack_recall_counts_cracks_wider_than_the_detection_threshold(
    renderer, box_mesh, facing_camera
):
    """Cracks of 1, 2 and 4 mm (DS1, DS2, DS3) seen at 0.8 mm/px: 1.25, 2.5 and 5 px
    across; detectable at >= 2 px, measurable at >= 3 px."""
    meshes = tuple(
        box_mesh(
            f"wall/south/s1/b{i}",
            (1.2 * i, 0.0, 0.0),
            (1.2 * i + 1.0, 0.2, 1.0),
            i + 1,
            state=i + 2,
            width_mm=w,
        )
        for i, w in enumerate((1.0, 2.0, 4.0))
    )
    scene = Scene(meshes)
    # f = 1000 px at 0.8 m: 0.8 mm/px; each view frames one wall's crack (1.28 m wide)
    cams = [facing_camera(1.2 * i + 0.5, 0.5, 0.8, 1280, 720, 1000.0) for i in range(3)]
    surface, acc, m = _score(renderer, scene, cams, 320)
    widths = np.unique(np.round(surface.crack_width_mm, 6))
    assert widths == pytest.approx([1.0, 2.0, 4.0])
    px = {w: acc.crack_px[np.isclose(surface.crack_width_mm, w)] for w in (1.0, 2.0, 4.0)}
    for w, expect in ((1.0, 1.25), (2.0, 2.5), (4.0, 5.0)):
        assert np.median(px[w]) == pytest.approx(expect, rel=1e-6)
    assert m["crack_detect_ds1"] == 0.0 and m["crack_measure_ds1"] == 0.0
    assert m["crack_detect_ds2"] > 0.99 and m["crack_measure_ds2"] == 0.0
    assert m["crack_detect_ds3"] > 0.99 and m["crack_measure_ds3"] > 0.99
    assert m["damaged_ds1"] == m["damaged_ds2"] == m["damaged_ds3"] == 1
    assert (m["visible_ds1"], m["visible_ds2"], m["visible_ds3"]) == (0, 1, 1)
    # crack length: one sample per texel of centre line, 191 texels of line per wall
    for w in (1.0, 2.0, 4.0):
        length = surface.crack_length_m[np.isclose(surface.crack_width_mm, w)].sum()
        assert length == pytest.approx(0.955, abs=0.01)


@pytest.mark.gl
def test_the_inspectable_surface_is_the_outside_of_a_hollow_building(renderer, box_mesh):
    """Four walls and a roof around a room with a partition: the outer faces are
    inspectable, the partition and the inner faces are not (nor the open base)."""
    parts = [
        ((0.0, 0.0, 0.0), (6.0, 0.2, 3.0)),  # south
        ((0.0, 3.8, 0.0), (6.0, 4.0, 3.0)),  # north
        ((0.0, 0.2, 0.0), (0.2, 3.8, 3.0)),  # west
        ((5.8, 0.2, 0.0), (6.0, 3.8, 3.0)),  # east
        ((0.0, 0.0, 3.0), (6.0, 4.0, 3.2)),  # roof
        ((2.9, 0.2, 0.0), (3.1, 3.8, 3.0)),  # the partition inside
    ]
    meshes = tuple(
        box_mesh(f"part{i}", lo, hi, i + 1, texel_m=0.02) for i, (lo, hi) in enumerate(parts)
    )
    scene = Scene(meshes)
    s = mark_exterior(renderer, scene, sample_surface(meshes, 0.1))
    assert s.exterior is not None
    partition = s.instance == 6
    assert not s.exterior[partition].any()
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([6.0, 4.0, 3.2])
    on_hull = (np.isclose(s.points, lo, atol=1e-6) | np.isclose(s.points, hi, atol=1e-6)).any(
        axis=1
    )
    outward = (s.normals * (s.points - (lo + hi) / 2)).sum(axis=1) > 0
    base = np.isclose(s.points[:, 2], 0.0) & (s.normals[:, 2] < -0.5)
    outer = on_hull & outward & ~base
    assert s.exterior[outer].mean() > 0.99
    inner = ~on_hull & ~partition
    assert not s.exterior[inner].any()
    assert not s.exterior[base].any()

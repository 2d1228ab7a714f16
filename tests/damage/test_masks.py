"""Crack, spall and blob masks on synthetic FE-like fields with known structure."""

import cv2
import numpy as np
import pytest

from rastergen.damage.fragility import DamageParameters
from rastergen.damage.masks import (
    blob,
    blob_radius,
    component_masks,
    crack_mask,
    spall_mask,
    width_texels,
)
from rastergen.seeding import Seeds

H, W = 240, 320


def _diagonal_field():
    """A plastic-strain band along the panel diagonal, compression at two corners."""
    yy, xx = np.mgrid[0:H, 0:W]
    dist = np.abs(yy / H - xx / W)
    plastic = np.exp(-((dist / 0.05) ** 2)).astype(np.float32)
    corners = np.exp(-(((yy / H) ** 2 + (xx / W) ** 2) / 0.02))
    corners += np.exp(-(((1 - yy / H) ** 2 + (1 - xx / W) ** 2) / 0.02))
    return plastic, np.clip(corners, 0, 1).astype(np.float32)


def _params(state=2, width=3.0, count=6, length=0.85, radius=0.05, area=0.1):
    return DamageParameters(state, width, length, count, radius, area, False)


def test_blob_is_closed_and_star_shaped():
    rng = Seeds(1).child("blob").rng()
    for _ in range(20):
        r = blob_radius(50.0, rng)
        # a radius function of the angle, positive everywhere: star-shaped about the centre;
        # it closes: the jump from the last sample to the first is no bigger than any step
        assert (r > 0).all()
        steps = np.abs(np.diff(np.r_[r, r[0]]))
        assert steps[-1] <= steps[:-1].max() * 1.5 + 1e-9
        assert r.min() >= 0.6 * 50 and r.max() <= 1.4 * 50  # roughness bounds the shape
    for k in range(10):
        centre = (120.0 + k, 160.0 - k)
        m = blob((H, W), centre, 50.0, rng)
        n_regions, _ = cv2.connectedComponents(m.astype(np.uint8))
        assert n_regions == 2 and m[int(centre[0]), int(centre[1])]  # one piece, centred
        assert 0.5 * np.pi * 50**2 < m.sum() < 1.8 * np.pi * 50**2


def test_crack_width_converts_to_texels_at_any_density():
    assert width_texels(2.0, 2.0) == 1 and width_texels(2.0, 0.5) == 4
    assert width_texels(5.0, 1.0) == 5 and width_texels(0.01, 2.0) == 1  # never lost
    plastic, _ = _diagonal_field()
    widths = []
    for texel_mm in (0.5, 1.0):
        crack, wmap = crack_mask(plastic, _params(width=3.0), texel_mm, Seeds(2).rng())
        assert crack.any() and np.allclose(wmap[crack], 3.0) and not wmap[~crack].any()
        # measured width across the crack, in texels: distance transform to the edge
        inside = cv2.distanceTransform(crack.astype(np.uint8), cv2.DIST_L2, 3)
        widths.append(2 * np.median(inside[inside > 0]) * texel_mm)
    assert widths[0] == pytest.approx(widths[1], rel=0.5)  # same mm width at both densities


def test_cracks_lie_where_the_plastic_strain_is_high():
    plastic, _ = _diagonal_field()
    crack, _ = crack_mask(plastic, _params(), 1.0, Seeds(3).rng())
    assert crack.sum() > 100
    assert plastic[crack].mean() > np.quantile(plastic, 0.75)


def test_spalls_are_their_blobs_in_the_crushed_zone():
    plastic, comp = _diagonal_field()
    blobs = []
    spall = spall_mask(comp, plastic, _params(area=0.05), Seeds(4).rng(), blobs=blobs)
    assert spall.any() and blobs
    # S = the union of the compact spall blobs, each of the area of S_b & S_E, where the
    # compression exceeds its S_b's mean
    explained = np.zeros_like(spall)
    for patch, threshold in blobs:
        explained |= patch
        assert comp[patch].mean() > threshold
    assert np.array_equal(spall, explained)
    assert comp[spall].mean() > 3 * comp.mean()  # blobs start where crushing is
    assert 0.05 <= spall.mean() <= 0.05 + 0.05  # sized by the area ratio (one blob over)


def _solidity(region: np.ndarray) -> float:
    """Area over the area of the convex hull of the region's texel centres' outline."""
    contours, _ = cv2.findContours(
        region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    hull = np.zeros(region.shape, np.uint8)
    cv2.fillPoly(hull, [cv2.convexHull(np.concatenate(contours))], 1)
    return float(region.sum() / hull.sum())


def test_spalls_are_compact_chipped_patches_on_a_rough_field():
    """On a rough compression field (many ridges, as a real FE field), whose level sets
    inside a blob are thin wings, every spall is still a compact patch: solidity (area
    over convex hull area) above 0.75 and a deep inside (largest inscribed radius at
    least half the radius of a disc of its area); the outline is chipped (more corners
    than a smooth blob's)."""
    plastic, corners = _diagonal_field()
    for seed in range(4):
        rng = np.random.default_rng(seed)  # the test's field only
        ridges = cv2.GaussianBlur(rng.random((H, W)).astype(np.float32), (0, 0), 10)
        ridges = (ridges - ridges.min()) / (ridges.max() - ridges.min())
        comp = np.clip(ridges**3 + 0.5 * corners, 0, 1).astype(np.float32)
        spall = spall_mask(comp, plastic, _params(area=0.05), Seeds(seed).rng())
        assert 0.05 <= spall.mean() <= 0.1  # the area ratio As
        assert comp[spall].mean() > 1.5 * comp.mean()  # where the compression damage is
        n, regions = cv2.connectedComponents(spall.astype(np.uint8))
        assert n > 2
        for k in range(1, n):
            region = regions == k
            assert _solidity(region) > 0.75
            inner = cv2.distanceTransform(np.pad(region, 1).astype(np.uint8), cv2.DIST_L2, 5)
            assert inner.max() > 0.5 * np.sqrt(region.sum() / np.pi)


def test_spall_outlines_are_chipped():
    from rastergen.damage.masks import spall_outline

    rng = Seeds(9).rng()
    for _ in range(10):
        r = spall_outline(40.0, rng)
        assert (r > 0.5 * 40).all() and (r < 1.5 * 40).all()
        # piecewise straight between corners at four octaves: the radius' second
        # difference has many sharp kinks (a smooth blob's has none)
        kinks = np.abs(np.diff(np.r_[r, r[:2]], 2)) > 0.05
        assert kinks.sum() >= 16


def test_ds0_has_no_spalls_and_only_hairline_cracks():
    plastic, comp = _diagonal_field()
    p = DamageParameters(0, 0.01, 0.01, 1, 0.001, 0.01, False)
    m = component_masks(plastic, comp, plastic, p, 2.0, (H, W), Seeds(5).rng())
    assert not m.spall.any()
    assert (m.crack_width_mm[m.crack] <= 0.01).all()


def test_masks_are_deterministic_per_stream():
    plastic, comp = _diagonal_field()
    a = component_masks(plastic, comp, plastic, _params(state=3), 1.0, (H, W), Seeds(6).rng())
    b = component_masks(plastic, comp, plastic, _params(state=3), 1.0, (H, W), Seeds(6).rng())
    c = component_masks(plastic, comp, plastic, _params(state=3), 1.0, (H, W), Seeds(7).rng())
    assert np.array_equal(a.crack, b.crack) and np.array_equal(a.spall, b.spall)
    assert not np.array_equal(a.crack, c.crack)
    assert not (a.crack & a.spall).any()  # a spalled texel shows the spall, not the crack


def test_depth_maps_are_bounded_and_where_their_masks_are():
    plastic, comp = _diagonal_field()
    m = component_masks(
        plastic,
        comp,
        plastic,
        _params(state=3, area=0.1),
        1.0,
        (H, W),
        Seeds(8).rng(),
        max_depth_mm=40.0,
    )
    assert m.spall.any() and m.crack.any()
    assert (m.spall_depth_mm[~m.spall] == 0).all() and (m.spall_depth_mm <= 40).all()
    assert (m.spall_depth_mm[m.spall] >= 0).all() and m.spall_depth_mm.max() > 20
    assert (m.crack_depth_mm[~m.crack] == 0).all() and (m.crack_depth_mm <= 40).all()
    # deeper cracks where the plastic strain is higher
    c = m.crack
    assert np.corrcoef(m.crack_depth_mm[c], plastic[c])[0, 1] > 0.8


def test_a_spall_has_a_ledge_rim_before_its_cavity():
    from rastergen.damage.masks import LEDGE_MM, RIM_MM

    plastic, comp = _diagonal_field()
    texel = 2.0
    m = component_masks(plastic, comp, plastic, _params(state=3), texel, (H, W), Seeds(8).rng())
    rim, spall, depth = m.spall_rim, m.spall, m.spall_depth_mm
    assert rim is not None and rim.any() and not (rim & ~spall).any()
    # the rim holds every spall texel on the outline, and reaches no farther in than
    # 1.5 RIM_MM
    outline = spall & ~(cv2.erode(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    assert not (outline & ~rim).any()
    inside = cv2.distanceTransform(np.pad(spall, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
    assert inside[rim].max() * texel <= 1.5 * RIM_MM + texel
    assert (spall & ~rim).sum() > 0.25 * spall.sum()  # a cavity inside the ring
    assert np.array_equal(depth[rim], np.full(rim.sum(), LEDGE_MM, np.float32))  # a flat ledge
    assert (depth[spall & ~rim] > LEDGE_MM).all()  # the cavity starts below it


def test_the_spall_field_is_the_outline_below_a_texel():
    """The field's bilinear zero crossing is the polygon's outline within a fifth of a
    texel, the field is positive exactly on the texels whose centre lies inside, and a
    small island of intact finish enclosed by spalls is filled."""
    from rastergen.damage.masks import _angles, spall_field, spall_outline

    rng = Seeds(10).rng()
    r = spall_outline(12.0, rng)
    t = _angles(len(r))
    poly = np.stack([30 + r * np.cos(t), 25 + r * np.sin(t)], -1)
    field = spall_field((60, 70), [poly])
    pts = Seeds(11).rng().uniform((5, 5), (55, 45), (5000, 2))
    inside = np.array(
        [cv2.pointPolygonTest(poly.astype(np.float32), (float(x), float(y)), True) for x, y in pts]
    )
    st = pts - 0.5
    i0 = np.floor(st).astype(int)
    f = st - i0
    x0, y0 = i0[:, 0], i0[:, 1]
    value = (field[y0, x0] * (1 - f[:, 0]) + field[y0, x0 + 1] * f[:, 0]) * (1 - f[:, 1]) + (
        field[y0 + 1, x0] * (1 - f[:, 0]) + field[y0 + 1, x0 + 1] * f[:, 0]
    ) * f[:, 1]
    wrong = (value > 0) != (inside > 0)
    assert wrong.mean() < 0.01 and (np.abs(inside[wrong]) < 0.2).all()
    # four rectangles framing a 2 x 2 texel island
    squares = [
        np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], float)
        for x0, y0, x1, y1 in (
            (10, 10, 24, 16),
            (10, 18, 24, 24),
            (10, 10, 16, 24),
            (18, 10, 24, 24),
        )
    ]
    open_ = spall_field((40, 40), squares)
    filled = spall_field((40, 40), squares, fill_below=10.0)
    assert open_[17, 17] < 0 and filled[17, 17] > 0
    assert np.array_equal(open_[:8] > 0, filled[:8] > 0)  # the rest as before


def test_fractal_noise_is_seeded_and_normalised():
    from rastergen.damage.masks import fbm_noise

    a = fbm_noise((64, 96), Seeds(1).rng())
    assert a.min() == 0 and a.max() == 1 and a.dtype == np.float32
    assert np.array_equal(a, fbm_noise((64, 96), Seeds(1).rng()))
    assert not np.array_equal(a, fbm_noise((64, 96), Seeds(2).rng()))


def test_centre_sampler_inverts_the_cumulative_weight_exactly():
    from rastergen.damage.masks import CentreSampler

    rng = np.random.default_rng(0)
    sheets = [rng.random((7, 11)).astype(np.float32), np.zeros((3, 5), np.float32)]
    sheets[0][2] = 0  # an empty row
    sheets.append(rng.random((4, 9)).astype(np.float32))
    sampler = CentreSampler(sheets)
    flat = np.concatenate([s.ravel().astype(np.float64) for s in sheets])
    cdf = np.cumsum(flat)
    starts = np.cumsum([0] + [s.size for s in sheets])
    for seed in range(300):
        x = np.random.default_rng(seed).random()
        k = int(np.searchsorted(cdf, x * cdf[-1], side="right"))
        i = int(np.searchsorted(starts, k, side="right")) - 1
        want = (i, divmod(k - int(starts[i]), sheets[i].shape[1]))
        assert sampler.draw(np.random.default_rng(seed)) == want
    counts = np.zeros(flat.size)
    draw_rng = np.random.default_rng(1)
    for _ in range(20000):
        i, (r, c) = sampler.draw(draw_rng)
        counts[starts[i] + r * sheets[i].shape[1] + c] += 1
    assert not counts[flat == 0].any()


def test_a_cropped_blob_holds_exactly_the_texels_of_the_full_one():
    from rastergen.damage.masks import _angles, blob_patch, blob_radius

    for k, centre in enumerate([(5.0, 7.0), (120.3, 160.8), (230.0, 315.0), (-3.0, 50.0)]):
        patch, (r0, c0) = blob_patch((H, W), centre, 40.0, Seeds(k).rng())
        full = np.zeros((H, W), bool)
        full[r0 : r0 + patch.shape[0], c0 : c0 + patch.shape[1]] = patch
        # reference: the same polygon filled on the whole image
        r = blob_radius(40.0, Seeds(k).rng())
        t = _angles(len(r))
        pts = np.stack([centre[1] + r * np.cos(t), centre[0] + r * np.sin(t)], -1)
        ref = np.zeros((H, W), np.uint8)
        cv2.fillPoly(ref, [np.round(pts * 16).astype(np.int32)], 1, cv2.LINE_8, shift=4)
        assert np.array_equal(full, ref.astype(bool))


def test_box_smoothing_matches_the_gaussian():
    from rastergen.damage.masks import smooth

    plastic, _ = _diagonal_field()
    for sigma in (2.0, 6.0, 15.0):
        got = smooth(plastic, sigma)
        ref = cv2.GaussianBlur(plastic, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
        assert np.abs(got - ref).max() < 0.04 * plastic.max()  # "within a few per cent"


def test_openings_carry_no_cracks_or_spalls():
    from rastergen.damage.masks import sheet_masks

    plastic, comp = _diagonal_field()
    valid = np.ones((H, W), bool)
    valid[60:180, 100:220] = False
    plastic = np.where(valid, plastic, 0)
    comp = np.where(valid, comp + 0.3 * plastic, 0)
    m = sheet_masks(
        [(plastic, comp, plastic)],
        _params(state=3, count=12, area=0.3),
        1.0,
        Seeds(9).rng(),
        (H, W),
        40.0,
        3.0,
        valid=[valid],
    )[0]
    assert m.crack.any() and m.spall.any()
    assert not (m.crack & ~valid).any() and not (m.spall & ~valid).any()
    # the hole's rim is not taken for a crack: few crack texels hug it
    rim = cv2.dilate((~valid).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & valid
    assert (m.crack & rim).sum() < 0.2 * rim.sum()

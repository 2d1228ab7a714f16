"""The camera (sensor) model: each stage against its closed form, the JPEG encoder, bad
input, and real renders on the EGL context with the model on (labels unchanged)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from rastergen.cameras import Camera, look_at
from rastergen.cli import main
from rastergen.core.colour import tonemap_srgb8
from rastergen.dataset.schema import MANIFEST_SCHEMA
from rastergen.dataset.writer import write_rgb
from rastergen.render.camera_model import (
    apply_camera_model,
    blur_field,
    camera_shot,
    draw_settings,
    flight_directions,
    motion_blur,
    sensor_noise,
    vignetting,
)
from rastergen.render.frame import PASSES, Frame
from rastergen.scene import scene_from_building
from rastergen.seeding import Seeds
from rastergen.spec.camera_model import CameraModelSpec
from rastergen.spec.render import RenderOptions
from rastergen.spec.sweep import FlightSpec
from rastergen.sweep.flight import blur_px

W, H = 64, 48


def _nadir(width: int, height: int, hfov: float, altitude: float) -> Camera:
    """A camera looking straight down from ``altitude`` (image x along world +x)."""
    R, t = look_at(np.array([0.0, 0.0, altitude]), np.zeros(3), up=(0.0, 1.0, 0.0))
    return Camera.from_fov(width, height, hfov, R, t, near=0.1, far=1000.0)


def _frame(camera: Camera, radiance: np.ndarray, depth: float) -> Frame:
    """A synthetic frame: flat ``depth`` everywhere, ``radiance`` (H, W, 3)."""
    d = np.full((camera.height, camera.width), depth, np.float32)
    rgb = tonemap_srgb8(radiance)
    return Frame(camera, {"rgb": rgb, "depth": d}, "synthetic", frozenset(PASSES), radiance)


def _spec(**sections) -> CameraModelSpec:
    return CameraModelSpec.model_validate(sections)


def test_the_shared_tone_curve_looks_up_the_same_bytes_it_would_compute():
    from rastergen.core.colour import _tonemap_exact

    rng = np.random.default_rng(2)
    x = (rng.random((200, 300, 3), dtype=np.float32) ** 3 * 8).astype(np.float32)
    x[0, :4, 0] = [-0.0, -2.0, 1e30, np.float32(0.18)]
    assert np.array_equal(tonemap_srgb8(x, 0.7), _tonemap_exact(x, 0.7))


# -- each stage against its model ----------------------------------------------------------


def test_noise_variance_matches_the_shot_and_read_model():
    """Poisson-Gaussian: var = x / full_well + (read / full_well)^2 in linear units, the
    mean unbiased; from a flat image at four levels (the lowest drawn exactly Poisson)."""
    spec = _spec(noise={"full_well_e": [8000, 12000], "read_noise_e": [4, 6]})
    s = draw_settings(spec, Seeds(3).child("frame", 0))
    assert s.full_well_e is not None and s.read_noise_e is not None
    assert 8000 <= s.full_well_e <= 12000 and 4 <= s.read_noise_e <= 6
    rng = np.random.default_rng(0)
    for level in (0.002, 0.05, 0.3, 0.9):
        flat = np.full((400, 500, 3), level, np.float32)
        noisy = sensor_noise(flat, s.full_well_e, s.read_noise_e, rng).astype(np.float64)
        expected = level / s.full_well_e + (s.read_noise_e / s.full_well_e) ** 2
        assert abs(noisy.var() / expected - 1) < 0.03, level  # sd of the estimate ~0.2 %
        assert abs(noisy.mean() - level) < 4 * np.sqrt(expected / noisy.size)


def test_noise_through_the_pipeline_is_deterministic_and_drawn_per_frame():
    cam = _nadir(W, H, 60.0, 20.0)
    frame = _frame(cam, np.full((H, W, 3), 0.2, np.float32), 20.0)
    spec = _spec(noise={"full_well_e": 2000, "read_noise_e": 3})
    a = apply_camera_model(frame, draw_settings(spec, Seeds(1).child("f", 0)), 1.0)[0]
    b = apply_camera_model(frame, draw_settings(spec, Seeds(1).child("f", 0)), 1.0)[0]
    c = apply_camera_model(frame, draw_settings(spec, Seeds(1).child("f", 1)), 1.0)[0]
    assert np.array_equal(a["rgb"], b["rgb"]) and not np.array_equal(a["rgb"], c["rgb"])
    assert a["rgb"].std() > 0.5  # visible noise at 2000 e- full well


def test_vignetting_follows_the_cos4_law():
    """V = 1 - s (1 - cos^4 theta), theta from the camera's own rays (an independent
    computation), and the pipeline applies exactly it before the tone curve."""
    cam = _nadir(96, 64, 90.0, 10.0)
    s = 0.7
    _, rays = cam.rays()
    cos = rays @ cam.R[2]
    expected = 1 - s * (1 - cos**4)
    v = vignetting(cam, s)
    assert np.abs(v - expected).max() < 1e-5
    assert v[32, 48] == pytest.approx(1.0, abs=1e-3) and v[0, 0] < 0.6  # centre, corner
    flat = np.full((64, 96, 3), 0.4, np.float32)
    out, record = apply_camera_model(
        _frame(cam, flat, 10.0), draw_settings(_spec(vignetting={"strength": s}), Seeds(0)), 1.0
    )
    assert record["vignetting"] == {"strength": s}
    assert np.array_equal(out["rgb"], tonemap_srgb8(flat * v[..., None]))


def test_blur_length_is_speed_times_exposure_over_gsd():
    """A point on a flat ground seen from a nadir camera flying sideways is smeared into
    a line of length speed x exposure / GSD (the sweep's ``blur_px`` at that GSD)."""
    cam = _nadir(161, 81, 60.0, 5.0)
    speed, exposure = 10.0, 0.1
    gsd_mm = 5.0 / cam.K[0, 0] * 1000.0
    length = blur_px(FlightSpec(speed_m_s=speed, exposure_s=exposure), gsd_mm)
    assert 10 < length < 60
    img = np.zeros((81, 161, 3), np.float32)
    img[40, 80] = 1.0
    du, dv = blur_field(cam, np.full((81, 161), 5.0, np.float32), np.array([speed, 0, 0]), exposure)
    assert np.allclose(np.hypot(du, dv), length, rtol=1e-5)
    assert np.abs(dv).max() < 1e-6  # along the image rows: world +x is image +x
    out = motion_blur(img, du, dv)[..., 0].astype(np.float64)
    profile = out.sum(0)
    assert profile.sum() == pytest.approx(1.0, rel=1e-3)
    x = np.arange(profile.size)
    mean = (profile * x).sum() / profile.sum()
    var = (profile * (x - mean) ** 2).sum() / profile.sum()
    # a box of the blur length, widened by bilinear sampling's triangle (variance 1/6)
    assert np.sqrt(12 * (var - 1 / 6)) == pytest.approx(length, rel=0.02)
    assert mean == pytest.approx(80.0, abs=0.05)  # centred on the exposure's midpoint
    # the pipeline draws the same blur from the spec and records its length
    spec = _spec(motion_blur={"speed_m_s": speed, "exposure_s": [exposure, exposure]})
    frame = _frame(cam, img, 5.0)
    _, record = apply_camera_model(frame, draw_settings(spec, Seeds(0)), 1.0, np.array([1, 0, 0]))
    assert record["motion_blur"]["max_px"] == pytest.approx(length, rel=1e-5)


def test_flight_directions_point_to_the_next_photo_and_ground_views_stand_still():
    c = np.array([[0, 0, 10], [4, 0, 10], [4, 3, 10]], float)
    d = flight_directions(c, "uav_survey")
    assert np.allclose(d, [[1, 0, 0], [0, 1, 0], [0, 1, 0]])
    assert not flight_directions(c, "ground").any()
    assert not flight_directions(c[:1], "facade_pass").any()


def test_chromatic_aberration_moves_red_and_blue_apart_at_the_corner():
    cam = _nadir(81, 61, 60.0, 10.0)
    img = np.zeros((61, 81, 3), np.float32)
    img[5, 5] = 1.0  # a white point near the top-left corner
    spec = _spec(chromatic_aberration={"lateral_px": 2.0})
    out, _ = apply_camera_model(_frame(cam, img, 10.0), draw_settings(spec, Seeds(0)), 1.0)
    rgb = out["rgb"].astype(float)

    def centroid(ch: np.ndarray) -> np.ndarray:
        v, u = np.nonzero(ch > 0)
        w = ch[v, u]
        return np.array([(u * w).sum(), (v * w).sum()]) / w.sum()

    centre = np.array([40.0, 30.0])
    r, g, b = (np.linalg.norm(centroid(rgb[..., k]) - centre) for k in range(3))
    assert r > g + 1.0 and b < g - 1.0  # red outwards, blue inwards (2 px at the corner)


def test_auto_exposure_brings_the_metered_luminance_to_the_key():
    cam = _nadir(W, H, 60.0, 20.0)
    dark = np.full((H, W, 3), 0.02, np.float32)
    spec = _spec(exposure={"mode": "auto", "key": 0.18, "ev_min": -8, "ev_max": 8})
    _, rec = apply_camera_model(_frame(cam, dark, 20.0), draw_settings(spec, Seeds(0)), 1.0)
    assert rec["exposure"]["ev"] == pytest.approx(np.log2(0.18 / 0.02), rel=1e-4)
    clamped = _spec(exposure={"mode": "auto", "key": 0.18, "ev_max": 1.0, "ev": 0.5})
    _, rec = apply_camera_model(_frame(cam, dark, 20.0), draw_settings(clamped, Seeds(0)), 1.0)
    assert rec["exposure"]["metered_ev"] == 1.0 and rec["exposure"]["ev"] == 1.5


def test_white_balance_by_colour_temperature_follows_the_planckian_locus():
    from rastergen.render.camera_model import planckian_xy, temperature_gains

    assert planckian_xy(2856) == pytest.approx((0.4476, 0.4074), abs=1.5e-3)  # CIE A
    assert planckian_xy(6504) == pytest.approx((0.3135, 0.3237), abs=1.5e-3)
    assert temperature_gains(6504) == pytest.approx([1, 1, 1])
    warm = temperature_gains(4500)  # the camera expects warmer light: the image cools
    assert warm[2] > 1.1 and warm[0] < 0.95 and warm[1] == pytest.approx(1)
    cam = _nadir(W, H, 60.0, 20.0)
    grey = np.full((H, W, 3), 0.18, np.float32)
    spec = _spec(white_balance={"temperature_k": 4500, "gain_r": 1.05})
    out, rec = apply_camera_model(_frame(cam, grey, 20.0), draw_settings(spec, Seeds(0)), 1.0)
    gains = warm * [1.05, 1, 1]
    assert rec["white_balance"]["total_gains"] == pytest.approx(gains.tolist())
    assert np.array_equal(out["rgb"], tonemap_srgb8(grey * gains.astype(np.float32)))


def test_a_new_setting_shifts_no_other_draw():
    seeds = Seeds(9).child("survey", "uav", "camera_model", 4)
    one = draw_settings(_spec(white_balance={"gain_r": [0.9, 1.1]}), seeds)
    two = draw_settings(
        _spec(white_balance={"gain_r": [0.9, 1.1], "gain_b": [0.9, 1.1]}, noise={}), seeds
    )
    assert one.gain_r == two.gain_r and two.gain_b != 1.0


def test_motion_blur_defaults_are_the_flight_models():
    spec = _spec(motion_blur={}).motion_blur
    assert spec is not None
    assert (spec.speed_m_s, spec.exposure_s) == (FlightSpec().speed_m_s, FlightSpec().exposure_s)


def test_jpeg_quality_changes_the_file_size(tmp_path):
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur((rng.random((120, 160, 3)) * 255).astype(np.uint8), (0, 0), 1.5)
    low = write_rgb(tmp_path / "low", img, 40)
    high = write_rgb(tmp_path / "high", img, 95)
    png = write_rgb(tmp_path / "lossless", img)
    assert (low.suffix, high.suffix, png.suffix) == (".jpg", ".jpg", ".png")
    assert high.stat().st_size > 1.5 * low.stat().st_size
    err = [np.abs(cv2.imread(str(p))[..., ::-1].astype(int) - img).mean() for p in (low, high)]
    assert err[1] < err[0]
    assert np.array_equal(cv2.imread(str(png))[..., ::-1], img)


# -- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("section", "field", "needle"),
    [
        ({"noise": {"full_well_e": [20000, 6000]}}, "noise.full_well_e", "min 20000 > max 6000"),
        ({"motion_blur": {"exposure_s": -0.01}}, "motion_blur.exposure_s", "-0.01: outside"),
        ({"white_balance": {"gain_b": [1.2, 0.9]}}, "white_balance.gain_b", "min 1.2 > max 0.9"),
        ({"vignetting": {"strength": 1.5}}, "vignetting.strength", "outside [0, 1]"),
        ({"exposure": {"mode": "auto", "ev_min": 2, "ev_max": 1}}, "exposure.ev_min", "> ev_max"),
    ],
)
def test_bad_settings_exit_2_naming_the_field(tmp_path, capsys, section, field, needle):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"building": "corner-1", "render": {"camera_model": section}}))
    assert main(["render", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"render.camera_model.{field}: " in err and needle in err
    assert not (tmp_path / "out").exists()


def test_a_bad_jpeg_quality_range_exits_2(tmp_path, capsys):
    cfg = tmp_path / "bad.yaml"
    out = {"format": "jpg", "jpeg_quality": [95, 60]}
    cfg.write_text(yaml.safe_dump({"building": "corner-1", "render": {"output": out}}))
    assert main(["render", str(cfg), "--out", str(tmp_path / "out")]) == 2
    assert "render.output.jpeg_quality: [95, 60]: min 95 > max 60" in capsys.readouterr().err


# -- real renders ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def linear_renderer():
    from rastergen.render.raster import RasterRenderer

    r = RasterRenderer(linear_rgb=True)
    yield r
    r.close()


def _corner(building) -> Camera:
    lo, hi = building.bounds()
    centre = (lo + hi) / 2
    R, t = look_at(centre + np.array([-14.0, -20.0, 9.0]), centre)
    return Camera.from_fov(W, H, 60.0, R, t, near=1.0, far=200.0)


FULL = {
    "exposure": {"mode": "auto", "ev": [-0.3, 0.3]},
    "white_balance": {"gain_r": [0.9, 1.1], "gain_b": [0.9, 1.1], "temperature_k": [5500, 7500]},
    "vignetting": {"strength": [0.5, 1.0]},
    "chromatic_aberration": {"lateral_px": [0.5, 1.5]},
    "motion_blur": {"speed_m_s": 5.0, "exposure_s": [0.04, 0.08]},
    "defocus": {"f_number": 1.4, "focus_m": 3.0, "focal_mm": 50.0},
    "noise": {"full_well_e": [3000, 6000], "read_noise_e": [2, 5]},
}


@pytest.mark.gl
def test_off_the_render_path_is_todays(renderer):
    """camera_model null: the renderer renders as before (no LINEAR variant, 8-bit
    target) and the frame passes through untouched (same object, same bytes)."""
    from rastergen.render import renderer_for

    with renderer_for(RenderOptions()) as r:
        assert r.linear_rgb is False
    opts = RenderOptions(output={"format": "png"})
    frame = _frame(_nadir(W, H, 60, 10), np.full((H, W, 3), 0.3, np.float32), 10.0)
    out, shot = camera_shot(frame, opts, Seeds(0), 1.0)
    assert out is frame and shot == {}


@pytest.mark.gl
def test_a_real_render_with_the_model_on_keeps_labels_exact(
    renderer, linear_renderer, small_building
):
    scene = scene_from_building(small_building)
    cam = _corner(small_building)
    today = renderer.render(scene, cam)
    linear = linear_renderer.render(scene, cam)
    assert linear.radiance is not None and linear.radiance.dtype == np.float32
    for name in PASSES:  # labels, depth, normals: bit for bit
        if name != "rgb":
            assert np.array_equal(today[name], linear[name]), name
    # neutral model: the shader's tone curve on every surface within a level (rounding);
    # the sky's grid may interpolate radiance where the shader interpolated colours
    neutral, _ = camera_shot(linear, RenderOptions(camera_model={}), Seeds(0), scene.exposure)
    diff = np.abs(neutral["rgb"].astype(int) - today["rgb"].astype(int)).max(-1)
    surface = today["depth"] > 0
    assert surface.mean() > 0.3 and diff[surface].max() <= 1
    assert diff[~surface].mean() < 3
    opts = RenderOptions(camera_model=FULL, output={"format": "jpg", "jpeg_quality": [80, 90]})
    seeds = Seeds(4).child("camera_model", 0)
    a, shot = camera_shot(linear, opts, seeds, scene.exposure, np.array([1.0, 0, 0]))
    b, _ = camera_shot(linear, opts, seeds, scene.exposure, np.array([1.0, 0, 0]))
    assert np.array_equal(a["rgb"], b["rgb"]) and not np.array_equal(a["rgb"], today["rgb"])
    for name in PASSES:
        if name != "rgb":
            assert a[name] is linear[name]
    assert 80 <= shot["jpeg_quality"] <= 90
    assert shot["camera_model"]["motion_blur"]["max_px"] > 0.5
    assert shot["camera_model"]["defocus"]["max_radius_px"] > 0.1


BUILDING = {
    "name": "tiny",
    "stories": 2,
    "story_heights": 3.0,
    "bays_x": 2,
    "bay_widths_x": 4.0,
    "bays_y": 1,
    "bay_widths_y": 4.0,
}


def _dataset_config(tmp_path: Path, name: str, **render) -> Path:
    data = {
        "seed": 5,
        "building": BUILDING,
        "geometry": {"texel_mm": 20.0},
        "render": {"width": 96, "height": 64, "camera": {"far": 2000.0}, **render},
        "dataset": {
            "damaged": False,
            "surveys": [{"plan": {"kind": "uav_survey", "rings": 1, "views_per_ring": 2}}],
        },
    }
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.gl
def test_generate_with_the_model_writes_jpeg_records_the_draws_and_keeps_labels(tmp_path):
    import jsonschema

    off, on = tmp_path / "off", tmp_path / "on"
    assert main(["generate", str(_dataset_config(tmp_path, "off.yaml")), "--out", str(off)]) == 0
    cfg = _dataset_config(
        tmp_path, "on.yaml", camera_model=FULL, output={"format": "jpg", "jpeg_quality": [70, 95]}
    )
    assert main(["generate", str(cfg), "--out", str(on)]) == 0
    a = [json.loads(x) for x in (off / "manifest.jsonl").read_text().splitlines()]
    b = [json.loads(x) for x in (on / "manifest.jsonl").read_text().splitlines()]
    assert len(a) == len(b) == 2
    for x, y in zip(a, b, strict=True):
        jsonschema.validate(y, MANIFEST_SCHEMA)
        assert "camera_model" not in x and "jpeg_quality" not in x
        assert y["files"]["rgb"].endswith(".jpg") and 70 <= y["jpeg_quality"] <= 95
        assert set(y["camera_model"]) == set(FULL)
        assert x["camera"] == y["camera"] and x["pose"] == y["pose"]
        for kind, path in x["files"].items():  # every label and depth file: same bytes
            if kind not in ("rgb", "preview"):
                assert (off / path).read_bytes() == (on / y["files"][kind]).read_bytes(), kind
        rgb = cv2.imread(str(on / y["files"]["rgb"]))
        assert rgb is not None and rgb.shape == (64, 96, 3)
    drawn = [y["camera_model"]["white_balance"]["gain_r"] for y in b]
    assert drawn[0] != drawn[1]  # drawn per frame
    assert (on / "previews" / "contact_b00.jpg").is_file()
    again = tmp_path / "again"  # same config and seed, same bytes (noise, JPEG included)
    assert main(["generate", str(cfg), "--out", str(again)]) == 0
    files = sorted(p.relative_to(on) for p in on.rglob("*") if p.is_file())
    for rel in files:
        if rel.name != "timing.json":
            assert (on / rel).read_bytes() == (again / rel).read_bytes(), rel


@pytest.mark.gl
def test_render_writes_the_jpeg_and_the_record_and_the_same_labels(tmp_path):
    base = {"building": "corner-1", "render": {"width": 96, "height": 64}}
    on = {**base, "render": {**base["render"], "camera_model": FULL,
                             "output": {"format": "jpg", "jpeg_quality": 90}}}  # fmt: skip
    for name, data in (("off", base), ("on", on)):
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data))
        out = str(tmp_path / name)
        assert main(["render", str(tmp_path / f"{name}.yaml"), "--out", out, "--no-cache"]) == 0
    off_dir, on_dir = tmp_path / "off", tmp_path / "on"
    assert (off_dir / "frame_rgb.png").is_file() and not (on_dir / "frame_rgb.png").exists()
    assert cv2.imread(str(on_dir / "frame_rgb.jpg")).shape == (64, 96, 3)
    record = json.loads((on_dir / "frame_camera.json").read_text())
    assert record["jpeg_quality"] == 90 and set(record["camera_model"]) == set(FULL)
    assert record["camera_model"]["motion_blur"]["max_px"] == 0  # one still: hovering
    for p in off_dir.glob("frame_*.png"):
        if p.name != "frame_rgb.png":
            assert p.read_bytes() == (on_dir / p.name).read_bytes(), p.name


@pytest.mark.gl
def test_a_distorted_camera_warps_the_radiance_like_the_image(
    renderer, linear_renderer, small_building
):
    scene = scene_from_building(small_building)
    lo, hi = small_building.bounds()
    centre = (lo + hi) / 2
    R, t = look_at(centre + np.array([-14.0, -20.0, 9.0]), centre)
    cam = Camera.from_fov(W, H, 60.0, R, t, 1.0, 200.0, (-0.2, 0.05, 0.0, 0.0, 0.0))
    today, linear = renderer.render(scene, cam), linear_renderer.render(scene, cam)
    assert linear.radiance is not None and linear.radiance.shape == (H, W, 3)
    assert np.array_equal(today["instance"], linear["instance"])
    surface = today["depth"] > 0
    # the same warp; interpolated in linear light instead of on sRGB values, which
    # differs only across texture edges (undistorted the two agree exactly, above)
    diff = np.abs(linear["rgb"].astype(int) - today["rgb"].astype(int)).max(-1)
    assert np.median(diff[surface]) == 0 and diff[surface].mean() < 5


@pytest.mark.gl
def test_the_cycles_backend_hands_out_the_radiance_it_tone_maps(small_building):
    from rastergen.render.cycles import INSTALL_HINT, CyclesRenderer, blender_python

    if blender_python() is None:
        pytest.skip(INSTALL_HINT)
    scene = scene_from_building(small_building)
    with CyclesRenderer(samples=2) as cycles:
        frame = cycles.render(scene, _corner(small_building), ["rgb", "instance", "depth"])
    assert frame.radiance is not None and frame.radiance.shape == (H, W, 3)
    assert np.array_equal(frame["rgb"], tonemap_srgb8(frame.radiance, scene.exposure))
    opts = RenderOptions(camera_model=FULL)
    out, shot = camera_shot(frame, opts, Seeds(1), scene.exposure, np.array([1.0, 0, 0]))
    assert out["instance"] is frame["instance"] and out["depth"] is frame["depth"]
    assert not np.array_equal(out["rgb"], frame["rgb"]) and "noise" in shot["camera_model"]


@pytest.mark.gl
def test_the_testbed_renders_through_the_configs_camera_model(linear_renderer, renderer):
    from rastergen.pipeline import BuildingRun
    from rastergen.spec import parse_config
    from rastergen.testing import Testbed

    frames = []
    for cm, r in ((None, renderer), (FULL, linear_renderer)):
        config = parse_config({"building": BUILDING, "geometry": {"texel_mm": 20.0},
                               "render": {"camera_model": cm}})  # fmt: skip
        bed = Testbed(BuildingRun(config, damaged=False, in_city=False), r)
        cams = bed.cameras(n=2, width=W, height=H) or [_corner(bed.run.building)] * 2
        frames.append([bed.render(c) for c in cams])
    off, on = frames
    for a, b in zip(off, on, strict=True):
        assert np.array_equal(a["instance"], b["instance"])
        assert not np.array_equal(a["rgb"], b["rgb"])
    assert np.array_equal(on[0]["rgb"], bed.render(cams[0])["rgb"])  # same camera, same shot

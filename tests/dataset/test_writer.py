import json

import cv2
import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.dataset.writer import INDEX_LABELS, colourise, depth_to_mm, write_frame
from rastergen.render.frame import Frame


def test_depth_in_millimetres_keeps_zero_and_saturates():
    depth = np.array([[0.0, 1.2344, 65.5349, 70.0]], np.float32)
    assert depth_to_mm(depth).tolist() == [[0, 1234, 65535, 65535]]


@pytest.mark.parametrize("name", sorted(INDEX_LABELS))
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int32])
def test_a_label_preview_paints_each_id_its_palette_colour(name, dtype):
    """Every id, its label's colour (BGR); ids past the last label, the last colour."""
    palette = INDEX_LABELS[name].palette()
    top = 256 if dtype == np.uint8 else 700
    ids = np.arange(top, dtype=dtype).reshape(-1, 4)
    got = colourise(name, ids)
    want = [palette[min(int(i), len(palette) - 1)][::-1] for i in ids.ravel()]
    assert got.dtype == np.uint8 and got.reshape(-1, 3).tolist() == [list(c) for c in want]


def test_written_files_hold_the_arrays_exactly(tmp_path):
    rng = np.random.default_rng(0)
    R, t = look_at((0, -10, 2), (0, 0, 2))
    cam = Camera.from_fov(20, 10, 60, R, t)
    arrays = {
        "rgb": rng.integers(0, 256, (10, 20, 3), dtype=np.uint8),
        "instance": rng.integers(0, 60000, (10, 20), dtype=np.uint16),
        "component_class": rng.integers(0, 11, (10, 20), dtype=np.uint8),
        "depth": rng.uniform(0, 80, (10, 20)).astype(np.float32),
        "normals": rng.normal(size=(10, 20, 3)).astype(np.float32),
    }
    write_frame(Frame(cam, arrays, "raster"), tmp_path, stem="f0")
    rgb = cv2.imread(str(tmp_path / "f0_rgb.png"))[:, :, ::-1]
    assert np.array_equal(rgb, arrays["rgb"])
    inst = cv2.imread(str(tmp_path / "f0_instance.png"), cv2.IMREAD_UNCHANGED)
    assert inst.dtype == np.uint16 and np.array_equal(inst, arrays["instance"])
    cls = cv2.imread(str(tmp_path / "f0_component_class.png"), cv2.IMREAD_UNCHANGED)
    assert cls.dtype == np.uint8 and np.array_equal(cls, arrays["component_class"])
    assert np.array_equal(np.load(tmp_path / "f0_depth.npy"), arrays["depth"])
    mm = cv2.imread(str(tmp_path / "f0_depth_mm.png"), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(mm, depth_to_mm(arrays["depth"]))
    assert (tmp_path / "preview" / "f0_instance.png").is_file()
    meta = json.loads((tmp_path / "f0_camera.json").read_text())
    assert np.allclose(meta["K"], cam.K) and np.allclose(meta["R_world_to_camera"], cam.R)
    assert np.allclose(meta["center_world"], [0, -10, 2])
    assert meta["distortion"]["k1"] == 0 and meta["backend"] == "raster"


def test_camera_json_reprojects_like_the_camera(tmp_path):
    R, t = look_at((3, -12, 4), (0, 0, 3))
    cam = Camera.from_fov(64, 48, 55, R, t, distortion=(-0.1, 0.01, 0, 0, 0))
    write_frame(Frame(cam, {"depth": np.ones((48, 64), np.float32)}, "raster"), tmp_path)
    meta = json.loads((tmp_path / "frame_camera.json").read_text())
    p = np.array([[1.0, 2.0, 3.0]])
    rvec, _ = cv2.Rodrigues(np.array(meta["R_world_to_camera"]))
    d = meta["distortion"]
    uv, _ = cv2.projectPoints(
        p,
        rvec,
        np.array(meta["t_world_to_camera"]),
        np.array(meta["K"]),
        np.array([d["k1"], d["k2"], d["p1"], d["p2"], d["k3"]]),
    )
    # the OpenCV model written out by hand: radial k1, k2 (k3, p1, p2 are 0 here)
    X, Y, Z = cam.R @ p[0] + cam.t
    x, y = X / Z, Y / Z
    r2 = x * x + y * y
    radial = 1 - 0.1 * r2 + 0.01 * r2 * r2
    expect = (cam.K[0, 0] * x * radial + cam.K[0, 2], cam.K[1, 1] * y * radial + cam.K[1, 2])
    assert uv.reshape(2) == pytest.approx(expect, abs=1e-6)
    assert not np.allclose(uv.reshape(2), cam.project(p)[0, :2])  # distortion moved it

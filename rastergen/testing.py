"""rastergen's pytest plugin: a damaged building a user's CI renders in seconds.

Installed with rastergen (entry point ``pytest11``: ``rastergen``), so a project that
depends on rastergen gets these fixtures with nothing to configure:

``rastergen_testbed`` (session)
    A ``Testbed``: the bundled ``configs/testing.yaml`` (a two-story damaged building in
    its city block, coarse texels and FE), prepared into the scene cache on first use
    (``$RASTERGEN_CACHE_DIR``, else ``~/.cache/rastergen/scenes``) and opened from it
    afterwards, with one raster renderer.
``rastergen_renderer`` (session)
    The testbed's ``RasterRenderer``.
``rastergen_cameras`` (session)
    Four 320x240 close-up cameras on the testbed's most damaged walls.
``rastergen_config`` (session)
    The config the testbed is made from; override it in a ``conftest.py`` to test on
    a building of your own.

And helpers that assert on labels: ``label_mask``, ``match``, ``assert_detects`` (a
detector's mask against the labels rastergen drew, with a pixel tolerance) and
``assert_labels_equal``. Example (README, "Testing your models")::

    from rastergen.testing import assert_detects

    def test_my_detector_finds_the_cracks(rastergen_testbed, rastergen_cameras):
        for camera in rastergen_cameras:
            frame = rastergen_testbed.render(camera)
            found = my_crack_detector(frame["rgb"])  # (H, W) bool
            assert_detects(found, frame, "crack", recall=0.6, tolerance_px=2)

Importing this module is cheap (pytest imports it in every session); rastergen's
pipeline and renderer load when a fixture is first used.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

if TYPE_CHECKING:
    from rastergen.cameras import Camera
    from rastergen.pipeline import BuildingRun, Timing
    from rastergen.render import Frame, RasterRenderer
    from rastergen.scene import Scene

__all__ = [
    "Scores",
    "Testbed",
    "assert_detects",
    "assert_labels_equal",
    "label_mask",
    "match",
]

#: the passes a testbed frame renders unless asked otherwise
PASSES = ("rgb", "component", "damage_state", "damage", "instance", "depth")


def bundled_config() -> Path:
    from rastergen.resources import config_path

    return config_path("testing.yaml")


class Testbed:
    """A prepared damaged building in its city with a renderer (``open``)."""

    __test__ = False  # not a test class, whatever a user's module imports it as

    def __init__(self, run: BuildingRun, renderer: RasterRenderer) -> None:
        self.run, self.renderer = run, renderer
        self.scene: Scene = run.survey_scene(0) if run.config.dataset else run.scene()
        renderer.prepare(self.scene)

    @classmethod
    def open(
        cls,
        config: str | Path | None = None,
        cache_dir: Path | None = None,
        building: int = 0,
        cache: bool = True,
    ) -> Testbed:
        """Building ``building`` of ``config`` (default: the bundled testbed), damaged,
        in its city, from the scene cache (``cache_dir``, else the default folder)."""
        from rastergen import pipeline
        from rastergen.render import RasterRenderer
        from rastergen.store.cache import SceneCache

        path = Path(config) if config is not None else bundled_config()
        cfg = pipeline.load_config(path)
        store = SceneCache(cache_dir) if cache else None
        run = pipeline.BuildingRun(cfg, building, True, path.parent, cache=store)
        run.prepared  # noqa: B018 - open or make it before the renderer starts
        # the config's camera model (render.camera_model) starts from linear radiance;
        # its ambient occlusion is baked into the prepared scene (render.ambient_occlusion)
        renderer = RasterRenderer(
            linear_rgb=cfg.render.camera_model is not None,
            ambient_occlusion=cfg.render.ambient_occlusion,
            ao_directions=cfg.render.ambient_occlusion_directions,
            windows=cfg.render.windows,
        )
        return cls(run, renderer)

    @property
    def timing(self) -> Timing:
        return self.run.timing

    @property
    def damage(self) -> list[dict[str, Any]]:
        """The damage table: per component its name, class, story, damage state and
        Table 4 parameters."""
        return list(self.run.record()["damage"])

    def views(self) -> list[Camera]:
        """The cameras of the config's surveys."""
        return [v.camera for views in self.run.views for v in views]

    def cameras(
        self, n: int = 4, width: int = 320, height: int = 240, gsd_mm: float = 2.0
    ) -> list[Camera]:
        """``n`` cameras, each looking straight at damage on one of the ``n`` most
        damaged walls (highest damage state first) from outside, at a ground sampling
        distance of ``gsd_mm`` per pixel, 60 degree field of view."""
        from rastergen.cameras import Camera, look_at
        from rastergen.cameras.pinhole import fov_intrinsics

        K = fov_intrinsics(width, height, 60.0)
        distance = gsd_mm / 1000.0 * K[0, 0]
        out = []
        for point, normal in _damage_targets(self.scene, n):
            eye = point + normal * distance
            up = (0.0, 0.0, 1.0) if abs(normal[2]) < 0.9 else (1.0, 0.0, 0.0)
            R, t = look_at(eye, point, up)
            out.append(Camera(K, width, height, R, t, near=0.05, far=500.0))
        return out

    def render(self, camera: Camera, passes: Sequence[str] = PASSES) -> Frame:
        """A frame of the testbed; with the config's ``render.camera_model`` its RGB is
        what that camera takes (settings drawn from a stream keyed by the camera's pose
        and intrinsics, so a camera gets the same image in any order; a hovering camera:
        no motion blur); the labels are the same either way."""
        import hashlib
        import json

        from rastergen.render.camera_model import camera_shot
        from rastergen.seeding import Seeds

        frame = self.renderer.render(self.scene, camera, passes)
        opts = self.run.config.render
        if opts.camera_model is None:
            return frame
        key = hashlib.blake2b(json.dumps(camera.to_json()).encode(), digest_size=8).hexdigest()
        seeds = Seeds(self.run.config.seed).child("testbed", "camera_model", key)
        return camera_shot(frame, opts, seeds, self.scene.exposure)[0]

    def close(self) -> None:
        self.renderer.close()
        if self.run.cache is not None:
            self.run.cache.wait()

    def __enter__(self) -> Testbed:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _damage_targets(scene: Scene, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Up to ``n`` (point, outward normal) on the most damaged walls: the damaged texel
    (spall, rebar or crack) nearest the middle of each wall's damage, in world space."""
    from rastergen.labels import COMPONENT, PAPER_COMPONENT_LUT
    from rastergen.materials.cracks import decode, decode_width

    wall = COMPONENT.by_name("wall").id
    ranked = []
    for i, m in enumerate(scene.meshes):
        if m.damage_map is None or m.inside_spall:
            continue
        if PAPER_COMPONENT_LUT[m.component_class] != wall:
            continue
        mask = m.damage_map > 0
        if m.crack_map is not None:
            o = decode(m.crack_map.offsets, m.crack_map.range)
            local = m.crack_map.half_width * decode_width(m.crack_map.offsets)
            mask |= np.hypot(o[..., 0], o[..., 1]) < local + 0.5
        count = int(mask.sum())
        if count:
            ranked.append((-m.damage_state, -count, i, mask))
    ranked.sort(key=lambda r: r[:3])
    out = []
    for _, _, i, mask in ranked[:n]:
        m = scene.meshes[i]
        rows, cols = np.nonzero(mask)
        h, w = mask.shape
        middle = np.array([cols.mean(), rows.mean()])
        k = int(np.argmin(np.hypot(cols - middle[0], rows - middle[1])))
        uv = np.array([(cols[k] + 0.5) / w, 1.0 - (rows[k] + 0.5) / h])  # row 0 at v = 1
        hit = _uv_to_world(m.vertices, m.normals, m.uvs, m.faces, uv)
        if hit is not None:
            out.append(hit)
    return out


def _uv_to_world(vertices, normals, uvs, faces, uv) -> tuple[np.ndarray, np.ndarray] | None:
    """The world point and normal where a mesh's UV map puts ``uv`` (None: nowhere)."""
    t = uvs[faces].astype(np.float64)  # (F, 3, 2)
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    v0, v1, v2 = b - a, c - a, uv - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-18
    den = np.where(ok, den, 1.0)
    s = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    r = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    inside = ok & (s >= -1e-9) & (r >= -1e-9) & (s + r <= 1 + 1e-9)
    if not inside.any():
        return None
    f = int(np.argmax(inside))
    wa = 1 - s[f] - r[f]
    corners = faces[f]
    point = wa * vertices[corners[0]] + s[f] * vertices[corners[1]] + r[f] * vertices[corners[2]]
    normal = normals[corners].astype(np.float64).sum(0)
    return point.astype(np.float64), normal / max(np.linalg.norm(normal), 1e-12)


# -- assertions ------------------------------------------------------------------------
def label_mask(frame: Frame, label: str) -> np.ndarray:
    """(H, W) bool of the pixels ``frame`` labels ``label``: a damage class ("crack",
    "spall", "rebar"), a damage state ("ds0" ... "ds3"), or a component ("wall",
    "column", "beam", "window", "frame", "balcony")."""
    from rastergen.labels import COMPONENT, DAMAGE, DAMAGE_STATE

    for labels, passname in (
        (DAMAGE, "damage"),
        (DAMAGE_STATE, "damage_state"),
        (COMPONENT, "component"),
    ):
        names = [x.name for x in labels.labels]
        if label in names:
            if passname not in frame.arrays:
                raise KeyError(f"label {label!r} needs the {passname!r} pass in the frame")
            return frame.arrays[passname] == labels.by_name(label).id
    raise KeyError(
        f"label {label!r}: not a damage class, damage state or component; allowed: "
        + ", ".join(x.name for s in (DAMAGE, DAMAGE_STATE, COMPONENT) for x in s.labels[1:])
    )


@dataclass(frozen=True)
class Scores:
    """Pixel scores of a predicted mask against the truth, with a tolerance."""

    recall: float  # truth pixels with a prediction within the tolerance
    precision: float  # predicted pixels with truth within the tolerance
    truth: int  # truth pixels
    predicted: int  # predicted pixels

    @property
    def f1(self) -> float:
        s = self.recall + self.precision
        return 2 * self.recall * self.precision / s if s else 0.0


def match(predicted: np.ndarray, truth: np.ndarray, tolerance_px: int = 0) -> Scores:
    """Recall and precision of ``predicted`` against ``truth`` ((H, W) bool), counting a
    pixel as matched when the other mask has a pixel within ``tolerance_px`` (chessboard
    distance), as crack-detection benchmarks score thin structures."""
    import cv2

    p = np.asarray(predicted).astype(bool)
    t = np.asarray(truth).astype(bool)
    if p.shape != t.shape:
        raise ValueError(f"predicted mask {p.shape} and truth {t.shape} differ in size")
    if tolerance_px > 0:
        kernel = np.ones((2 * tolerance_px + 1,) * 2, np.uint8)
        near_p = cv2.dilate(p.astype(np.uint8), kernel).astype(bool)
        near_t = cv2.dilate(t.astype(np.uint8), kernel).astype(bool)
    else:
        near_p, near_t = p, t
    nt, np_ = int(t.sum()), int(p.sum())
    recall = float((t & near_p).sum() / nt) if nt else 1.0
    precision = float((p & near_t).sum() / np_) if np_ else (1.0 if not nt else 0.0)
    return Scores(recall, precision, nt, np_)


def assert_detects(
    predicted: np.ndarray,
    frame: Frame,
    label: str = "crack",
    recall: float = 0.8,
    precision: float = 0.0,
    tolerance_px: int = 2,
) -> Scores:
    """Assert that ``predicted`` ((H, W) bool) finds at least ``recall`` of the pixels
    ``frame`` labels ``label``, and that at least ``precision`` of it lies on them,
    within ``tolerance_px``; returns the scores."""
    s = match(predicted, label_mask(frame, label), tolerance_px)
    if s.truth == 0:
        raise AssertionError(f"the frame shows no {label!r} pixels: nothing to detect")
    if s.recall < recall or s.precision < precision:
        raise AssertionError(
            f"{label}: recall {s.recall:.3f} (needed {recall}), precision {s.precision:.3f} "
            f"(needed {precision}) within {tolerance_px} px; {s.truth} labelled pixels, "
            f"{s.predicted} predicted"
        )
    return s


def assert_labels_equal(a: Frame, b: Frame, passes: Sequence[str] | None = None) -> None:
    """Assert that two frames hold the same labels (and depth) bit for bit, naming the
    first pass that differs, how many pixels differ and the first one."""
    names = passes or sorted((set(a.arrays) & set(b.arrays)) - {"rgb"})
    for name in names:
        x, y = a.arrays[name], b.arrays[name]
        if x.shape != y.shape or x.dtype != y.dtype:
            raise AssertionError(f"{name}: {x.shape} {x.dtype} against {y.shape} {y.dtype}")
        same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else x == y
        if same.ndim == 3:
            same = same.all(axis=2)
        if not same.all():
            r, c = (int(v[0]) for v in np.nonzero(~same))
            raise AssertionError(
                f"{name}: {int((~same).sum())} pixels differ, first at row {r}, column {c} "
                f"({x[r, c]!r} against {y[r, c]!r})"
            )


# -- the fixtures ------------------------------------------------------------------------
@pytest.fixture(scope="session")
def rastergen_config() -> Path:
    """The config of the session's testbed (override it to use your own)."""
    return bundled_config()


@pytest.fixture(scope="session")
def rastergen_testbed(rastergen_config: Path) -> Iterator[Testbed]:
    """The session's ``Testbed``: prepared on first use, from the scene cache after."""
    bed = Testbed.open(rastergen_config)
    yield bed
    bed.close()


@pytest.fixture(scope="session")
def rastergen_renderer(rastergen_testbed: Testbed) -> RasterRenderer:
    return rastergen_testbed.renderer


@pytest.fixture(scope="session")
def rastergen_cameras(rastergen_testbed: Testbed) -> list[Camera]:
    return rastergen_testbed.cameras(4)

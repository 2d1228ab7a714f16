"""Benchmark: how close the raster backend comes to the Cycles path tracer.

A fixed set of views of the quickstart scene (its building, damaged, in its city
block: UAV views at two heights, ground views, facade close-ups; under a high, a
middle and a low sun, and overcast) is rendered by both backends with the same scene
and camera: the raster backend as ``rastergen generate`` renders, Cycles at
``--samples`` (256 by default) with OpenImageDenoise. Cycles is the reference. Per
view and overall:

* mean FLIP (NVIDIA's perceptual error, the ``flip-evaluator`` package, LDR sRGB at
  67 pixels per degree) and SSIM (scikit-image, on the sRGB images, channel-wise),
  over the whole image and inside masks from the raster backend's exact labels:
  walls (``component_class`` wall and parapet), windows (pane and frame), ground and
  road (``scene`` ground, road, marking, sidewalk, curb), and shadowed pixels (surface
  points the sun does not reach: facing away from it, or with a shadow caster on the
  way to it, found by ray casting the scene's casters with trimesh, an independent
  reference);
* the raster backend's frame time: every pass at the benchmark size, and the image
  pass alone at 1920x1080 (the realism budget is stated for it), medians of
  ``--repeat`` frames after a warm-up.

The camera model is off in both backends, so the comparison is of light transport.
Not a test: it takes minutes (Cycles). ``--out DIR`` writes per view the raster image,
the Cycles image and the FLIP map side by side (``<view>.png``), the Cycles image alone
(``<view>.cycles.png``, lossless) and ``fidelity.json``. ``--reference DIR`` takes the
Cycles images from such an earlier run instead of rendering them (the same config, size
and samples, checked against its ``fidelity.json``): Cycles does not depend on the raster
backend, so a change to the raster side is measured in minutes, not an hour.

    python tools/bench_fidelity.py [--width 480 --height 270] [--samples 256] [--out DIR]
        [--reference DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MASKS = ("all", "walls", "windows", "ground", "shadow")
#: a compass azimuth (degrees from north, clockwise) and an elevation, or "overcast"
SUNS = {
    "high": (200.0, 72.0, False),
    "mid": (198.0, 53.0, False),  # the issue-17 finding: b00_ground_0000's sun
    "low": (240.0, 12.0, False),
    "low-east": (105.0, 14.0, False),
    "overcast": (198.0, 53.0, True),
}


@dataclass(frozen=True)
class ViewSpec:
    name: str
    eye: tuple[float, float, float]  # offset from the building's bounds (see _place)
    target: tuple[float, float, float]
    hfov_deg: float
    sun: str


def views() -> tuple[ViewSpec, ...]:
    """The benchmark's views; coordinates are fractions of the building's bounding box
    (0: its min corner, 1: its max corner) plus metres beyond it, as (fraction, metres)
    pairs flattened: see ``_place``."""
    return (
        ViewSpec("uav-high", (-0.5, -1.2, 3.5), (0.5, 0.5, 0.3), 60, "high"),
        ViewSpec("uav-low", (1.8, -1.3, 1.4), (0.5, 0.5, 0.4), 60, "mid"),
        ViewSpec("uav-low-overcast", (-0.9, 2.2, 1.4), (0.5, 0.5, 0.4), 60, "overcast"),
        ViewSpec("ground-south", (0.5, -2.0, 0.18), (0.5, 0.5, 0.35), 70, "mid"),
        ViewSpec("ground-south-low", (0.5, -2.0, 0.18), (0.5, 0.5, 0.35), 70, "low"),
        ViewSpec("ground-east-morning", (2.2, 0.2, 0.18), (0.5, 0.5, 0.35), 70, "low-east"),
        ViewSpec("ground-north-shade", (0.7, 3.0, 0.18), (0.5, 0.5, 0.35), 70, "high"),
        ViewSpec("ground-north-overcast", (0.7, 3.0, 0.18), (0.5, 0.5, 0.35), 70, "overcast"),
        ViewSpec("closeup-south", (0.9, -0.3, 0.18), (0.9, 0.0, 0.18), 55, "mid"),
        ViewSpec("closeup-south-grazing", (0.9, -0.3, 0.18), (0.9, 0.0, 0.18), 55, "low"),
    )


def _place(frac: tuple[float, float, float], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A point at fractions of the building's bounding box (beyond 0..1: outside it)."""
    return lo + np.asarray(frac) * (hi - lo)


def _camera(v: ViewSpec, lo, hi, width: int, height: int):
    from rastergen.cameras import Camera, look_at

    R, t = look_at(_place(v.eye, lo, hi), _place(v.target, lo, hi))
    return Camera.from_fov(width, height, v.hfov_deg, R, t, near=0.1, far=2000.0)


def _shadow_mask(scene, frame, sun: np.ndarray) -> np.ndarray:
    """Pixels whose surface point the sun does not reach (ray cast with trimesh)."""
    import trimesh

    cam = frame.camera
    depth = frame["depth"]
    hit = depth > 0
    v, u = np.nonzero(hit)
    pix = np.stack([u + 0.5, v + 0.5, np.ones_like(u, float)], -1)
    rays = pix @ np.linalg.inv(cam.K).T * depth[v, u][:, None]
    world = (rays - cam.t) @ cam.R
    normal = frame["normals"][v, u].astype(float)
    away = normal @ sun <= 0.0
    casters = [m for m in scene.meshes if m.casts_shadow]
    offsets = np.cumsum([0] + [len(m.vertices) for m in casters[:-1]])
    mesh = trimesh.Trimesh(
        np.concatenate([m.vertices for m in casters]),
        np.concatenate([m.faces + o for m, o in zip(casters, offsets, strict=True)]),
        process=False,
    )
    origins = world + normal * 0.02
    blocked = mesh.ray.intersects_any(origins, np.broadcast_to(sun, origins.shape))
    out = np.zeros(depth.shape, bool)
    out[v, u] = away | blocked
    return out


def _masks(scene, frame, sun: np.ndarray) -> dict[str, np.ndarray]:
    cc, sc = frame["component_class"], frame["scene"]
    return {
        "all": np.ones(cc.shape, bool),
        "walls": np.isin(cc, (4, 10)),
        "windows": np.isin(cc, (5, 6)),
        "ground": np.isin(sc, (2, 3, 4, 5, 6)),
        "shadow": _shadow_mask(scene, frame, sun),
    }


def _scores(ref: np.ndarray, test: np.ndarray, masks: dict) -> tuple[dict, dict, np.ndarray]:
    import flip_evaluator as flip
    from skimage.metrics import structural_similarity

    fmap, _, _ = flip.evaluate(ref / 255.0, test / 255.0, "LDR", applyMagma=False)
    fmap = np.asarray(fmap).reshape(ref.shape[:2])
    _, smap = structural_similarity(ref, test, channel_axis=2, full=True, data_range=255)
    smap = smap.mean(-1)

    def over(m: np.ndarray, k: str) -> float | None:
        return float(m[masks[k]].mean()) if masks[k].sum() >= 50 else None

    return {k: over(fmap, k) for k in masks}, {k: over(smap, k) for k in masks}, fmap


def _median_ms(raster, scene, cam, passes, repeat: int) -> float:
    raster.render(scene, cam, passes)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        raster.render(scene, cam, passes)
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def _check_reference(args: argparse.Namespace) -> None:
    """Exit 2 unless ``--reference`` holds Cycles images of this config, size and samples."""
    meta = args.reference / "fidelity.json"
    if not meta.is_file():
        raise SystemExit(f"error: --reference {args.reference}: no fidelity.json (an --out folder)")
    old = json.loads(meta.read_text())["args"]
    if old.get("reference"):
        raise SystemExit(f"error: --reference {args.reference}: its Cycles images are reused too")
    for key in ("config", "width", "height", "samples"):
        if old.get(key) != getattr(args, key):
            raise SystemExit(
                f"error: --reference {args.reference}: {key} was {old.get(key)!r}, "
                f"this run's is {getattr(args, key)!r}"
            )


def _stored(folder: Path, view: str, shape: tuple[int, ...]) -> np.ndarray:
    """The Cycles image of ``view`` an earlier run wrote (RGB uint8)."""
    import cv2

    img = cv2.imread(str(folder / f"{view}.cycles.png"), cv2.IMREAD_COLOR)
    if img is None or img.shape != shape:
        raise SystemExit(f"error: --reference {folder}: no {view}.cycles.png of shape {shape}")
    return img[..., ::-1].copy()


def _fmt(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    ap.add_argument("--width", type=int, default=480)
    ap.add_argument("--height", type=int, default=270)
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=5, help="raster frames timed per view")
    ap.add_argument("--only", nargs="*", help="view names (default: all)")
    ap.add_argument("--out", type=Path, help="write side-by-side images and fidelity.json")
    ap.add_argument(
        "--reference",
        type=Path,
        help="reuse the Cycles images of an earlier --out run (same config, size, samples)",
    )
    ap.add_argument(
        "--no-ao", action="store_true", help="raster backend without the baked ambient occlusion"
    )
    ap.add_argument(
        "--windows",
        choices=("interior", "plain"),
        help="raster window panes (default: the config's render.windows)",
    )
    args = ap.parse_args()

    import cv2

    from rastergen.pipeline import BuildingRun, load_config
    from rastergen.render import PASSES
    from rastergen.render.cycles import CyclesRenderer
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene.solar import daylight_at
    from rastergen.store.cache import SceneCache

    config = load_config(args.config)
    ao = config.render.ambient_occlusion and not args.no_ao
    windows = args.windows or config.render.windows
    run = BuildingRun(config, 0, cache=SceneCache())
    lo, hi = run.building.bounds()
    chosen = [v for v in views() if not args.only or v.name in args.only]
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    if args.reference:
        _check_reference(args)
    # Cycles is started only to render (a --reference run needs no Blender)
    cycles = (
        contextlib.nullcontext()
        if args.reference
        else CyclesRenderer(samples=args.samples, denoise=True)
    )
    with RasterRenderer(ambient_occlusion=ao, windows=windows) as raster, cycles as cyc:
        for v in chosen:
            az, el, overcast = SUNS[v.sun]
            sun, sky = daylight_at(az, el, overcast)
            scene = run.scene(sun, sky)  # the prepared meshes under this view's light
            cam = _camera(v, lo, hi, args.width, args.height)
            ras = raster.render(scene, cam, PASSES)
            t = time.perf_counter()
            if args.reference:
                ref = {"rgb": _stored(args.reference, v.name, ras["rgb"].shape)}
            else:
                ref = cyc.render(scene, cam, ("rgb",))
            cycles_s = None if args.reference else time.perf_counter() - t
            masks = _masks(scene, ras, sun.unit())
            flip_by, ssim_by, fmap = _scores(ref["rgb"], ras["rgb"], masks)
            full_ms = _median_ms(raster, scene, cam, PASSES, args.repeat)
            cam_hd = _camera(v, lo, hi, 1920, 1080)
            rgb_ms = _median_ms(raster, scene, cam_hd, ("rgb",), args.repeat)
            rows.append(
                {
                    "view": v.name,
                    "sun": v.sun,
                    "flip": flip_by,
                    "ssim": ssim_by,
                    "raster_ms": full_ms,
                    "raster_rgb_1080p_ms": rgb_ms,
                    "cycles_s": cycles_s,
                    "shadow_share": float(masks["shadow"].mean()),
                }
            )
            print(f"{v.name}: FLIP {flip_by['all']:.3f}  SSIM {ssim_by['all']:.3f}", flush=True)
            if args.out:
                heat = cv2.applyColorMap(np.uint8(np.clip(fmap, 0, 1) * 255), cv2.COLORMAP_MAGMA)
                side = np.hstack([ras["rgb"][..., ::-1], ref["rgb"][..., ::-1], heat])
                cv2.imwrite(str(args.out / f"{v.name}.png"), side)
                cv2.imwrite(str(args.out / f"{v.name}.cycles.png"), ref["rgb"][..., ::-1])

    print(
        f"\nraster vs Cycles ({args.samples} samples, denoised), {args.width}x{args.height}, "
        f"{args.config}, ambient occlusion {'on' if ao else 'off'}, windows {windows}; mean "
        "FLIP (lower is closer) and SSIM (higher is closer) per mask\n"
    )
    head = ["view", "sun", *(f"FLIP {m}" for m in MASKS), *(f"SSIM {m}" for m in MASKS)]
    head += ["raster ms", "rgb 1080p ms"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        cells = [r["view"], r["sun"], *(_fmt(r["flip"][m]) for m in MASKS)]
        cells += [_fmt(r["ssim"][m]) for m in MASKS]
        cells += [f"{r['raster_ms']:.1f}", f"{r['raster_rgb_1080p_ms']:.1f}"]
        print("| " + " | ".join(cells) + " |")

    def mean(key: str, m: str) -> float | None:
        vals = [r[key][m] for r in rows if r[key][m] is not None]
        return float(np.mean(vals)) if vals else None

    overall = {
        "flip_mean": {m: mean("flip", m) for m in MASKS},
        "ssim_mean": {m: mean("ssim", m) for m in MASKS},
        "flip_worst": max(r["flip"]["all"] for r in rows),
        "worst_view": max(rows, key=lambda r: r["flip"]["all"])["view"],
        "cycles_from": str(args.reference) if args.reference else None,
        "raster_ms_median": statistics.median(r["raster_ms"] for r in rows),
        "raster_rgb_1080p_ms_median": statistics.median(r["raster_rgb_1080p_ms"] for r in rows),
    }
    cells = ["**mean**", "", *(_fmt(overall["flip_mean"][m]) for m in MASKS)]
    cells += [_fmt(overall["ssim_mean"][m]) for m in MASKS]
    cells += [f"{overall['raster_ms_median']:.1f}", f"{overall['raster_rgb_1080p_ms_median']:.1f}"]
    print("| " + " | ".join(cells) + " |")
    print(f"\nworst view: {overall['worst_view']} (FLIP {overall['flip_worst']:.3f})")
    if args.out:
        (args.out / "fidelity.json").write_text(
            json.dumps(
                {
                    "args": vars(args)
                    | {"out": str(args.out), "reference": args.reference and str(args.reference)},
                    "views": rows,
                    "overall": overall,
                },
                indent=2,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()

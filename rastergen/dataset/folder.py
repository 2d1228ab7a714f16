"""A dataset folder on disk: its layout, its frame files, the manifest and resuming.

Layout of a dataset folder::

    dataset.json               rastergen version, config hash, the resolved config
    labels.json                every label set (ids, names, colours)
    split.json                 train / test building ids
    buildings/<b>.json         spec, peak drifts, damage table, split
    manifest.jsonl             one line per complete frame (camera, pose, plan, sun, label
                               pixel counts, files)
    images/<frame>.png         RGB (8-bit sRGB); images/<frame>.jpg with render.output
                               format jpg
    labels/<set>/<frame>.png   index PNGs: component_class, component, damage_state,
                               damage, scene (8-bit), instance (16-bit); crack, spall,
                               rebar (0/1 masks)
    labels/packed/<frame>.png  with dataset.pack_labels instead of the 8-bit sets: RGBA,
                               one set per channel (``PACKED``); ``read_labels`` reads
                               either layout
    depth/<frame>.png          16-bit millimetres (0 = none, 65535 = 65.535 m or farther)
    depth/<frame>.npy          float32 metres (dataset.depth_float)
    normals/<frame>.npy        float32 world normals (dataset.normals)
    previews/<frame>.jpg       RGB beside colourised labels and depth
    previews/contact_<b>.jpg   contact sheet of a building's frames
    stats.json, report.md      frames, components per damage state, label pixels, ground
                               motions per building and split (``rastergen.dataset.stats``)
    timing.json                per-stage seconds of the last run (not part of the data)

Every file is written under a temporary name and renamed into place; a frame is
complete when its manifest line is written, after all its files (``read_manifest``
drops a torn last line). The run that fills the folder is ``rastergen.generate``.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Collection
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from rastergen import __version__
from rastergen.dataset.writer import atomic_write, colourise, depth_to_mm, write_png, write_rgb
from rastergen.errors import ConfigError
from rastergen.labels import DAMAGE, LABEL_SETS, PAPER_COMPONENT_LUT
from rastergen.render.frame import Frame
from rastergen.spec import RunConfig
from rastergen.spec.dataset import DatasetOptions

INDEX_SETS = ("component_class", "component", "damage_state", "damage", "scene")
MASKS = {name: DAMAGE.by_name(name).id for name in ("crack", "spall", "rebar")}
#: the channels (R, G, B, A) of ``labels/packed/<frame>.png`` (``dataset.pack_labels``);
#: ``component`` and the masks follow from them (``read_labels``)
PACKED = ("component_class", "damage_state", "damage", "scene")
_LAYOUT = ("images", "labels", "depth", "normals", "previews", "buildings")
_FILES = (
    "dataset.json",
    "labels.json",
    "split.json",
    "manifest.jsonl",
    "timing.json",
    "config.yaml",
    "stats.json",
    "report.md",
)


def building_id(index: int) -> str:
    return f"b{index:02d}"


def config_hash(resolved: dict[str, Any]) -> str:
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- files --------------------------------------------------------------------------


def write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _npy(path: Path, array: np.ndarray) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.save(f, array)

    atomic_write(path, write)


#: a crack narrower than this share of its pixel's footprint (GSD) cannot be resolved
#: in the frame: its pixels go into the ignore mask (as Tokaido marks unresolvable damage)
RESOLVABLE_PX = 0.5


def crack_width_labels(frame: Frame, widths_um: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The frame's crack width map, (H, W) uint16 micrometres (0: no crack), from its
    crack pixels and their instance's crack width (``widths_um``, by every 16-bit
    instance id; a component's cracks share one width, ``rastergen.damage.masks``), and
    its ignore
    mask, (H, W) uint8 1 where the crack is narrower than ``RESOLVABLE_PX`` of the
    pixel's GSD (depth / focal length); None without depth."""
    a = frame.arrays
    crack = a["damage"] == MASKS["crack"]
    width = np.where(crack, widths_um[a["instance"]], np.uint16(0)).astype(np.uint16)
    if "depth" not in a:
        return width, None
    fx = float(frame.camera.K[0, 0])
    gsd_um = a["depth"].astype(np.float64) * 1e6 / fx  # micrometres of surface per pixel
    ignore = crack & (width < RESOLVABLE_PX * gsd_um)
    return width, ignore.astype(np.uint8)


def write_frame_files(
    frame: Frame,
    out: Path,
    fid: str,
    options: DatasetOptions,
    jpeg_quality: int | None = None,
    crack_widths_um: np.ndarray | None = None,
) -> dict[str, str]:
    """Every file of one frame (RGB as JPEG at ``jpeg_quality`` where given; the crack
    width map and ignore mask where ``crack_widths_um``, the crack width by instance id,
    is given); returns {kind: path relative to ``out``}."""
    files: dict[str, str] = {}
    a = frame.arrays

    def rel(p: Path) -> str:
        return p.relative_to(out).as_posix()

    if "rgb" in a:
        files["rgb"] = rel(write_rgb(out / "images" / fid, a["rgb"], jpeg_quality))
    if options.pack_labels and all(n in a for n in PACKED):
        p = out / "labels" / "packed" / f"{fid}.png"
        write_png(p, np.stack([a[n] for n in PACKED], -1), "label")
        files["packed"] = rel(p)
    else:
        for name in INDEX_SETS:
            if name in a:
                p = out / "labels" / name / f"{fid}.png"
                write_png(p, a[name])
                files[name] = rel(p)
    if "instance" in a:
        p = out / "labels" / "instance" / f"{fid}.png"
        write_png(p, a["instance"].astype(np.uint16, copy=False), "instance")
        files["instance"] = rel(p)
    if "damage" in a and "packed" not in files:
        for name, value in MASKS.items():
            p = out / "labels" / name / f"{fid}.png"
            write_png(p, (a["damage"] == value).view(np.uint8), "mask")
            files[name] = rel(p)
    if crack_widths_um is not None and "damage" in a and "instance" in a:
        width, ignore = crack_width_labels(frame, crack_widths_um)
        p = out / "labels" / "crack_width" / f"{fid}.png"
        write_png(p, width, "instance")
        files["crack_width"] = rel(p)
        if ignore is not None:
            p = out / "labels" / "ignore" / f"{fid}.png"
            write_png(p, ignore, "mask")
            files["ignore"] = rel(p)
    if "depth" in a:
        p = out / "depth" / f"{fid}.png"
        write_png(p, depth_to_mm(a["depth"]), "depth")
        files["depth_mm"] = rel(p)
        if options.depth_float:
            p = out / "depth" / f"{fid}.npy"
            _npy(p, a["depth"].astype(np.float32))
            files["depth"] = rel(p)
    if options.normals and "normals" in a:
        p = out / "normals" / f"{fid}.npy"
        _npy(p, a["normals"].astype(np.float32))
        files["normals"] = rel(p)
    if options.previews:
        p = out / "previews" / f"{fid}.jpg"
        atomic_write(
            p, lambda tmp: cv2.imwrite(str(tmp), preview(frame), [cv2.IMWRITE_JPEG_QUALITY, 85])
        )
        files["preview"] = rel(p)
    return files


#: the label sets whose pixels each manifest line counts (``pixels``; ``stats.json``)
COUNTED = ("component", "damage_state", "damage")


def pixel_counts(frame: Frame) -> dict[str, dict[str, int]]:
    """Per label set of ``COUNTED`` the frame has: its pixels per label name, nonzero
    counts only, in id order."""
    out: dict[str, dict[str, int]] = {}
    for name in COUNTED:
        if name in frame.arrays:
            labels = LABEL_SETS[name].labels
            counts = np.bincount(frame.arrays[name].ravel(), minlength=len(labels))
            out[name] = {lab.name: int(counts[lab.id]) for lab in labels if counts[lab.id]}
    return out


def read_labels(
    out: Path, entry: dict[str, Any], names: Collection[str] | None = None
) -> dict[str, np.ndarray]:
    """Every label set of the frame of manifest line ``entry`` in the dataset ``out``, as
    arrays: the index sets, ``instance`` (uint16), the 0/1 masks, and where the dataset
    has them ``crack_width`` (uint16 micrometres) and ``ignore`` (0/1), whether the
    dataset packs its labels or not. ``names``: only these sets (and no file more than
    they need: a mask the dataset does not keep comes from ``damage``)."""
    files, labels = entry["files"], {}
    wanted = set(names) if names is not None else None
    if wanted is not None and any(m in wanted and m not in files for m in MASKS):
        wanted.add("damage")  # the masks of a packed dataset

    def read(key: str) -> np.ndarray:
        img = cv2.imread(str(out / files[key]), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ConfigError([f"{files[key]}: missing or not an image"])
        return img

    if "packed" in files and (wanted is None or wanted & {*PACKED, "component", *MASKS}):
        bgra = read("packed")  # OpenCV gives the channels as B, G, R, A
        for name, c in zip(PACKED, (2, 1, 0, 3), strict=True):
            labels[name] = np.ascontiguousarray(bgra[..., c])
        labels["component"] = np.take(PAPER_COMPONENT_LUT, labels["component_class"])
    for name in (*INDEX_SETS, "instance", *MASKS, "crack_width", "ignore"):
        if name in files and (wanted is None or name in wanted):
            labels[name] = read(name)
    if "damage" in labels:
        for name, value in MASKS.items():
            labels.setdefault(name, (labels["damage"] == value).astype(np.uint8))
    return labels


def preview(frame: Frame, height: int = 180) -> np.ndarray:
    """BGR strip: RGB, component, damage state, damage and depth, each ``height`` tall."""
    a = frame.arrays
    h, w = frame.camera.height, frame.camera.width
    size = (max(1, round(w * height / h)), height)
    # labels subsampled (nearest) before colourising: a preview never mixes label colours
    rows = np.linspace(0, h - 1, size[1]).round().astype(int)
    cols = np.linspace(0, w - 1, size[0]).round().astype(int)
    tiles = []
    if "rgb" in a:
        # resized, then BGR (a reversed-stride view of the full image costs 14 ms to copy)
        tiles.append(cv2.resize(a["rgb"], size, interpolation=cv2.INTER_AREA)[..., ::-1])
    names = ("component", "damage_state", "damage", "depth")
    tiles += [colourise(n, a[n].take(rows, 0).take(cols, 1)) for n in names if n in a]
    return np.concatenate(tiles, 1)


def contact_sheet(out: Path, frames: list[str], bid: str, columns: int = 8) -> Path | None:
    """A grid of a building's RGB frames (from disk, so a resumed run makes the same)."""
    thumbs = []
    for fid in frames:
        path = out / "images" / f"{fid}.png"
        img = cv2.imread(str(path if path.is_file() else path.with_suffix(".jpg")))
        if img is not None:
            h, w = img.shape[:2]
            thumbs.append(cv2.resize(img, (160, max(1, round(160 * h / w)))))
    if not thumbs:
        return None
    # every thumb 160 px wide; a cell as tall as the tallest (surveys of other aspect
    # ratios: a 3:2 ring beside 16:9 close-ups), each thumb at its cell's top
    th, tw = max(t.shape[0] for t in thumbs), 160
    rows = -(-len(thumbs) // columns)
    sheet = np.zeros((rows * th, min(columns, len(thumbs)) * tw, 3), np.uint8)
    for k, t in enumerate(thumbs):
        r, c = divmod(k, columns)
        sheet[r * th : r * th + t.shape[0], c * tw : (c + 1) * tw] = t
    p = out / "previews" / f"contact_{bid}.jpg"
    atomic_write(p, lambda tmp: cv2.imwrite(str(tmp), sheet, [cv2.IMWRITE_JPEG_QUALITY, 85]))
    return p


# -- the output folder ---------------------------------------------------------------


def open_dataset(out: Path, digest: str, resume: bool, force: bool) -> dict[str, dict[str, Any]]:
    """Check ``out`` and return the complete frames already in it (frame id -> manifest
    entry). Refuses a folder that holds something else (exit 2), never deletes what is
    not a rastergen dataset."""
    if out.exists() and not out.is_dir():
        raise ConfigError([f"--out: {out} exists and is not a folder"])
    if not out.exists() or not any(out.iterdir()):
        return {}
    meta_path = out / "dataset.json"
    if not meta_path.is_file():
        raise ConfigError(
            [f"--out: {out} is not empty and holds no rastergen dataset; refusing to write there"]
        )
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError([f"--out: {meta_path} is unreadable ({err})"]) from None
    same = meta.get("config_hash") == digest
    if force:
        for name in _LAYOUT:
            shutil.rmtree(out / name, ignore_errors=True)
        for name in _FILES:
            (out / name).unlink(missing_ok=True)
        return {}
    if not same:
        raise ConfigError(
            [
                f"--out: {out} holds the dataset of another config (hash "
                f"{meta.get('config_hash')}, this one {digest}); use --force to replace it "
                "or another folder"
            ]
        )
    if not resume:
        raise ConfigError(
            [
                f"--out: {out} already holds this config's dataset; use --resume to complete it "
                "or --force to start over"
            ]
        )
    for name in _LAYOUT:  # files a killed run left half-written under temporary names
        for tmp in (out / name).rglob(".*.tmp*"):
            tmp.unlink(missing_ok=True)
    for tmp in out.glob(".*.tmp*"):
        tmp.unlink(missing_ok=True)
    return read_manifest(out)


def read_manifest(out: Path) -> dict[str, dict[str, Any]]:
    """Complete frames of ``manifest.jsonl``; a torn last line (a killed run) is cut off,
    and entries whose files are missing are dropped (their frames are made again)."""
    path = out / "manifest.jsonl"
    if not path.is_file():
        return {}
    good: list[str] = []
    done: dict[str, dict[str, Any]] = {}
    for line in path.read_text(encoding="utf-8").splitlines(keepends=True):
        if not line.endswith("\n"):
            break
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            break
        if all((out / f).is_file() for f in entry.get("files", {}).values()):
            done[entry["frame"]] = entry
            good.append(line)
    write_text(path, "".join(good))
    return done


# -- the run ---------------------------------------------------------------------------


def split_of(config: RunConfig, k: int) -> str:
    """``train`` or ``test``: building ``k``'s split (default: the last building is the
    test set when there are several)."""
    assert config.dataset is not None
    tests = config.dataset.split.test_buildings
    if tests is None:
        tests = [config.building_count() - 1] if config.building_count() > 1 else []
    return "test" if k in tests else "train"


def write_meta(
    out: Path, config: RunConfig, resolved: dict[str, Any], digest: str, frames: int
) -> None:
    """``dataset.json``, ``labels.json``, ``split.json`` and ``config.yaml``."""
    write_text(
        out / "dataset.json",
        json.dumps(
            {
                "rastergen": __version__,
                "config_hash": digest,
                "frames": frames,
                "buildings": [building_id(k) for k in range(config.building_count())],
                "config": resolved,
            },
            indent=1,
        )
        + "\n",
    )
    write_text(
        out / "labels.json",
        json.dumps({n: s.to_json() for n, s in LABEL_SETS.items()}, indent=1) + "\n",
    )
    split: dict[str, list[str]] = {"train": [], "test": []}
    for k in range(config.building_count()):
        split[split_of(config, k)].append(building_id(k))
    write_text(out / "split.json", json.dumps(split, indent=1) + "\n")
    write_text(out / "config.yaml", yaml.safe_dump(resolved, sort_keys=False))

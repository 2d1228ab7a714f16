"""``rastergen generate``: a complete, exactly annotated dataset (the paper's QuakeCity).

Per building (``b00``, ``b01``, ...): spec -> geometry -> global and local analysis ->
damage -> materials -> city and lighting -> the views of every survey -> frames.
Generation is sharded by (building, survey): a shard's views, lighting and files
depend on the config, the root seed and the shard alone, so shards can be made in
any order or on other machines and give the same files.

Layout of a dataset folder::

    dataset.json               rastergen version, config hash, the resolved config
    labels.json                every label set (ids, names, colours)
    split.json                 train / test building ids
    buildings/<b>.json         spec, peak drifts, damage table, split
    manifest.jsonl             one line per complete frame (camera, pose, plan, sun, files)
    images/<frame>.png         RGB (8-bit sRGB)
    labels/<set>/<frame>.png   index PNGs: component_class, component, damage_state,
                               damage, scene (8-bit), instance (16-bit); crack, spall,
                               rebar (0/1 masks)
    depth/<frame>.png          16-bit millimetres (0 = none, 65535 = 65.535 m or farther)
    depth/<frame>.npy          float32 metres (dataset.depth_float)
    normals/<frame>.npy        float32 world normals (dataset.normals)
    previews/<frame>.jpg       RGB beside colourised labels and depth
    previews/contact_<b>.jpg   contact sheet of a building's frames
    timing.json                per-stage seconds of the last run (not part of the data)

Every file is written under a temporary name and renamed into place; a frame is
complete when its manifest line is written, after all its files. ``resume`` skips
complete frames (and buildings whose frames are all complete, without analysing
them again), so an interrupted run finishes with the same files as an uninterrupted
one.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from rastergen import __version__
from rastergen.dataset.writer import atomic_write, write_png
from rastergen.errors import ConfigError
from rastergen.labels import DAMAGE, LABEL_SETS
from rastergen.render.frame import Frame

INDEX_SETS = ("component_class", "component", "damage_state", "damage", "scene")
MASKS = {name: DAMAGE.by_name(name).id for name in ("crack", "spall", "rebar")}
_LAYOUT = ("images", "labels", "depth", "normals", "previews", "buildings")
_FILES = (
    "dataset.json",
    "labels.json",
    "split.json",
    "manifest.jsonl",
    "timing.json",
    "config.yaml",
)


@dataclass(frozen=True)
class FrameJob:
    frame: str  # frame id: <building>_<plan>_<index>
    building: int
    survey: int
    view: object  # rastergen.cameras.plans.View


@dataclass
class Timing:
    seconds: dict[str, float] = field(default_factory=dict)

    def add(self, stage: str, dt: float) -> None:
        self.seconds[stage] = self.seconds.get(stage, 0.0) + dt


def building_id(index: int) -> str:
    return f"b{index:02d}"


def config_hash(resolved: dict) -> str:
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- files --------------------------------------------------------------------------


def _text(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _npy(path: Path, array: np.ndarray) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.save(f, array)

    atomic_write(path, write)


def write_frame_files(frame: Frame, out: Path, fid: str, options) -> dict[str, str]:
    """Every file of one frame; returns {kind: path relative to ``out``}."""
    from rastergen.dataset.writer import depth_to_mm

    files: dict[str, str] = {}
    a = frame.arrays

    def rel(p: Path) -> str:
        return p.relative_to(out).as_posix()

    if "rgb" in a:
        p = out / "images" / f"{fid}.png"
        write_png(p, a["rgb"][..., ::-1], cv2.IMWRITE_PNG_FILTER_SUB)
        files["rgb"] = rel(p)
    for name in INDEX_SETS:
        if name in a:
            p = out / "labels" / name / f"{fid}.png"
            write_png(p, a[name])
            files[name] = rel(p)
    if "instance" in a:
        p = out / "labels" / "instance" / f"{fid}.png"
        write_png(p, a["instance"].astype(np.uint16), cv2.IMWRITE_PNG_FILTER_UP)
        files["instance"] = rel(p)
    if "damage" in a:
        for name, value in MASKS.items():
            p = out / "labels" / name / f"{fid}.png"
            write_png(p, (a["damage"] == value).astype(np.uint8))
            files[name] = rel(p)
    if "depth" in a:
        p = out / "depth" / f"{fid}.png"
        write_png(p, depth_to_mm(a["depth"]), cv2.IMWRITE_PNG_FILTER_UP)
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


def preview(frame: Frame, height: int = 180) -> np.ndarray:
    """BGR strip: RGB, component, damage state, damage and depth, each ``height`` tall."""
    from rastergen.dataset.writer import colourise

    a = frame.arrays
    h, w = frame.camera.height, frame.camera.width
    size = (max(1, round(w * height / h)), height)
    # labels subsampled (nearest) before colourising: a preview never mixes label colours
    rows = np.linspace(0, h - 1, size[1]).round().astype(int)
    cols = np.linspace(0, w - 1, size[0]).round().astype(int)
    tiles = []
    if "rgb" in a:
        tiles.append(cv2.resize(a["rgb"][..., ::-1], size, interpolation=cv2.INTER_AREA))
    names = ("component", "damage_state", "damage", "depth")
    tiles += [colourise(n, a[n][np.ix_(rows, cols)]) for n in names if n in a]
    return np.concatenate(tiles, 1)


def contact_sheet(out: Path, frames: list[str], bid: str, columns: int = 8) -> Path | None:
    """A grid of a building's RGB frames (from disk, so a resumed run makes the same)."""
    thumbs = []
    for fid in frames:
        img = cv2.imread(str(out / "images" / f"{fid}.png"))
        if img is not None:
            h, w = img.shape[:2]
            thumbs.append(cv2.resize(img, (160, max(1, round(160 * h / w))), cv2.INTER_AREA))
    if not thumbs:
        return None
    th, tw = thumbs[0].shape[:2]
    rows = -(-len(thumbs) // columns)
    sheet = np.zeros((rows * th, min(columns, len(thumbs)) * tw, 3), np.uint8)
    for k, t in enumerate(thumbs):
        r, c = divmod(k, columns)
        sheet[r * th : (r + 1) * th, c * tw : (c + 1) * tw] = t[:th, :tw]
    p = out / "previews" / f"contact_{bid}.jpg"
    atomic_write(p, lambda tmp: cv2.imwrite(str(tmp), sheet, [cv2.IMWRITE_JPEG_QUALITY, 85]))
    return p


# -- the output folder ---------------------------------------------------------------


def open_dataset(out: Path, digest: str, resume: bool, force: bool) -> dict[str, dict]:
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


def read_manifest(out: Path) -> dict[str, dict]:
    """Complete frames of ``manifest.jsonl``; a torn last line (a killed run) is cut off,
    and entries whose files are missing are dropped (their frames are made again)."""
    path = out / "manifest.jsonl"
    if not path.is_file():
        return {}
    good: list[str] = []
    done: dict[str, dict] = {}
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
    _text(path, "".join(good))
    return done


# -- the run ---------------------------------------------------------------------------


class Progress:
    """Frames done, frames per second and ETA on stderr (a bar on a terminal)."""

    def __init__(self, total: int, done: int, enabled: bool = True) -> None:
        self.total, self.done, self.enabled = total, done, enabled
        self.t0, self.made, self.last = time.perf_counter(), 0, 0.0
        self.tty = sys.stderr.isatty()

    def tick(self, n: int = 1) -> None:
        self.done += n
        self.made += n
        now = time.perf_counter()
        if not self.enabled or (
            now - self.last < (0.2 if self.tty else 5.0) and self.done < self.total
        ):
            return
        self.last = now
        rate = self.made / max(now - self.t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        line = (
            f"[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} frames "
            f"{rate:.2f} frames/s ETA {eta:.0f} s"
        )
        sys.stderr.write(("\r" + line) if self.tty else (line + "\n"))
        if self.tty and self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


@dataclass
class GenerateResult:
    frames: int  # complete frames in the dataset
    made: int  # frames made by this run
    timing: dict[str, float]


def generate(
    config,
    config_path: Path,
    out: Path,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
) -> GenerateResult:
    """Make (or complete) the dataset of ``config`` in ``out``."""
    from rastergen.dataset.shard import frame_jobs, prepare_building, render_frame, upload

    resolved = config.model_dump(mode="json")
    digest = config_hash(resolved)
    done = open_dataset(out, digest, resume, force)
    opts = config.dataset
    base_dir = Path(config_path).parent
    timing = Timing()
    t = time.perf_counter()
    jobs, layouts = frame_jobs(config, base_dir)
    timing.add("cameras", time.perf_counter() - t)
    out.mkdir(parents=True, exist_ok=True)
    _write_meta(out, config, resolved, digest, len(jobs))
    bar = Progress(len(jobs), sum(j.frame in done for j in jobs), progress)
    made = 0
    from rastergen.render import renderer_for

    manifest = open(out / "manifest.jsonl", "a", encoding="utf-8")  # noqa: SIM115
    try:
        with renderer_for(config.render) as renderer, ThreadPoolExecutor(1) as io:
            for k in range(config.building_count()):
                mine = [j for j in jobs if j.building == k]
                todo = [j for j in mine if j.frame not in done]
                if not todo:
                    continue
                shard = prepare_building(config, k, layouts[k], base_dir, timing)
                _text(
                    out / "buildings" / f"{building_id(k)}.json",
                    json.dumps(shard.record, indent=1) + "\n",
                )
                t = time.perf_counter()
                upload(renderer, shard, todo[0], config)
                timing.add("upload", time.perf_counter() - t)
                pending = []
                t_loop = time.perf_counter()
                for job in todo:
                    t = time.perf_counter()
                    frame = render_frame(renderer, shard, job, config)
                    timing.add("render", time.perf_counter() - t)
                    pending.append(io.submit(_finish, frame, out, job, shard, config, timing))
                    made += 1
                    # in frame order, and at most two frames in flight (memory)
                    while pending and (pending[0].done() or len(pending) > 2):
                        manifest.write(pending.pop(0).result())
                        manifest.flush()
                        bar.tick()
                for f in pending:  # in frame order: the manifest stays in job order
                    manifest.write(f.result())
                    manifest.flush()
                    bar.tick()
                os.fsync(manifest.fileno())
                # wall time of rendering and writing (the writer overlaps the renderer)
                timing.add("frame loop", time.perf_counter() - t_loop)
                if opts.contact_sheet:
                    t = time.perf_counter()
                    contact_sheet(out, [j.frame for j in mine], building_id(k))
                    timing.add("write", time.perf_counter() - t)
    finally:
        manifest.close()
    complete = len(read_manifest(out))
    _text(out / "timing.json", json.dumps(timing.seconds, indent=1) + "\n")
    return GenerateResult(complete, made, timing.seconds)


def _finish(frame: Frame, out: Path, job: FrameJob, shard, config, timing: Timing) -> str:
    """Write one frame's files (on the writer thread); returns its manifest line."""
    t = time.perf_counter()
    files = write_frame_files(frame, out, job.frame, config.dataset)
    timing.add("write", time.perf_counter() - t)
    view = job.view
    survey = config.dataset.surveys[job.survey]
    entry = {
        "frame": job.frame,
        "building": building_id(job.building),
        "split": shard.split,
        "plan": survey.plan.name,
        "kind": survey.plan.kind,
        "waypoint": view.index,
        "pose": view.waypoint,
        "camera": frame.camera.to_json(),
        "sun": shard.lighting[job.survey].to_json(),
        "seed": shard.plan_seeds[job.survey],
        "backend": frame.backend,
        "files": files,
    }
    return json.dumps(entry, separators=(",", ":")) + "\n"


def _write_meta(out: Path, config, resolved: dict, digest: str, frames: int) -> None:
    from rastergen.dataset.shard import split_of

    _text(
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
    _text(
        out / "labels.json",
        json.dumps({n: s.to_json() for n, s in LABEL_SETS.items()}, indent=1) + "\n",
    )
    split = {"train": [], "test": []}
    for k in range(config.building_count()):
        split[split_of(config, k)].append(building_id(k))
    _text(out / "split.json", json.dumps(split, indent=1) + "\n")
    _text(out / "config.yaml", yaml.safe_dump(resolved, sort_keys=False))

"""``rastergen evaluate DATASET PREDICTIONS``: a model's label images scored against a
dataset's ground truth, the way the paper's Table 7 scores damage states by acquisition
strategy.

Predictions are index PNGs named like the dataset's frames, one folder per label set:
``PREDICTIONS/<set>/<frame>.png``, where ``<set>`` is one of ``component_class``,
``component``, ``damage_state``, ``damage``, ``scene`` (8- or 16-bit, the values the
dataset's ``labels.json`` gives) or a mask, ``crack``, ``spall``, ``rebar`` (0/1, or
0/255 as public crack datasets ship them). Each set found is scored over the frames
of the dataset it holds:

* per class IoU, precision, recall, F1; mean IoU, frequency-weighted IoU, accuracy
  (``rastergen.evaluate.metrics``);
* broken down by split, building and plan kind (the paper's acquisition strategies:
  UAV survey, facade, ground), whole frames each; and, pixel by pixel, by the
  component damage state under the pixel (truth's ``damage_state``) and by the
  pixel's ground sampling distance (depth / focal length, mm per pixel, in
  ``GSD_BINS_MM``);
* for a mask, also the boundary-tolerant score: precision, recall and F1 with a match
  within ``tolerance`` pixels (``--tolerance``, default 2).

Frames of the dataset without a prediction are counted and listed per set, not
scored. A prediction whose size is not its frame's, or that holds a value with no
label, is an error (exit 2) naming the file and the value; so is a folder that shares
no frame with the dataset. Results go to ``OUT``: ``metrics.json`` for machines,
``report.md`` and ``report.html`` for people, ``confusion/<set>.csv`` and
``confusion/<set>.png`` per set (every file written atomically).

The ``crack`` and ``damage`` sets leave out the truth's unresolvable crack pixels (the
dataset's ``labels/ignore``: narrower than half the pixel's GSD) and break the true
crack pixels down by the crack's width in pixels (``WIDTH_BINS_PX``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rastergen.dataset.folder import INDEX_SETS, MASKS, read_labels, read_manifest
from rastergen.errors import RastergenError
from rastergen.evaluate.metrics import Tolerant, bootstrap_ci, confusion, scores
from rastergen.labels import LABEL_SETS

#: ground sampling distance bins, mm per pixel: [0, 1), [1, 2), ... [16, inf)
GSD_BINS_MM = (0.0, 1.0, 2.0, 4.0, 8.0, 16.0)
#: the ``damage_state`` truth of a pixel, for the breakdown (id = DS + 1; 0: none)
STATE_NAMES = ("not_a_component", "DS0", "DS1", "DS2", "DS3")
#: frame-level breakdowns: the manifest field each reads
FRAME_GROUPS = ("split", "building", "kind")
#: the sets whose scores leave out the truth's unresolvable cracks (``labels/ignore``)
#: and break crack pixels down by the crack's width in pixels (``WIDTH_BINS_PX``)
IGNORED = ("crack", "damage")
#: crack width bins, pixels (width over GSD); below 0.5 px a crack is ignored
WIDTH_BINS_PX = (0.5, 1.0, 2.0, 4.0)


class EvaluateError(RastergenError):
    """Predictions that do not fit the dataset: names the file and the value. Exit 2."""

    exit_code = 2


def class_names(name: str) -> tuple[str, ...]:
    """The classes of label set ``name`` in id order (a mask: background, itself)."""
    if name in MASKS:
        return ("background", name)
    return tuple(lab.name for lab in LABEL_SETS[name].labels)


SETS = (*INDEX_SETS, *MASKS)


def width_bin_names() -> tuple[str, ...]:
    edges = WIDTH_BINS_PX
    out = [f"{a:g}-{b:g} px" for a, b in pairwise(edges)]
    return (*out, f">= {edges[-1]:g} px")


def gsd_bin_names() -> tuple[str, ...]:
    edges = GSD_BINS_MM
    out = [f"{a:g}-{b:g} mm/px" for a, b in pairwise(edges)]
    return (*out, f">= {edges[-1]:g} mm/px")


@dataclass
class SetResult:
    """What one label set's evaluation sums over frames."""

    name: str
    classes: tuple[str, ...]
    all: np.ndarray  # (n, n) confusion
    groups: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    tolerant: dict[str, Tolerant] = field(default_factory=dict)  # "all" and frame groups
    frames: int = 0
    missing: list[str] = field(default_factory=list)
    ignored: int = 0  # truth pixels left out: unresolvable cracks
    unmatched: int = 0  # prediction files named like no frame (not scored)
    per_frame: list[np.ndarray] = field(default_factory=list)  # each frame's confusion
    per_frame_tolerant: list[tuple[int, int, int, int]] = field(default_factory=list)
    # frames whose truth has none of the mask's class (undamaged surfaces), and of them
    # the frames and the pixels where the prediction has it: the false-alarm rate
    clean_frames: int = 0
    clean_alarms: int = 0
    clean_pixels: int = 0
    clean_alarm_pixels: int = 0

    def add(self, kind: str, value: str, c: np.ndarray) -> None:
        group = self.groups.setdefault(kind, {})
        if value in group:
            group[value] += c
        else:
            group[value] = c.copy()


def _read_prediction(path: Path, shape: tuple[int, int], n: int, mask: bool) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise EvaluateError(f"{path}: not an image")
    if img.ndim == 3:  # a grey PNG saved as RGB(A): every channel must agree
        if not all(np.array_equal(img[..., 0], img[..., i]) for i in range(1, 3)):
            raise EvaluateError(f"{path}: a colour image; a prediction is an index PNG")
        img = np.ascontiguousarray(img[..., 0])
    if img.shape != shape:
        h, w = img.shape
        raise EvaluateError(f"{path}: {w}x{h}, but frame {path.stem} is {shape[1]}x{shape[0]}")
    if mask:
        if img.size and img.max() == 255 and np.isin(img, (0, 255)).all():  # 0/255
            img = (img == 255).astype(np.uint8)
        bad = img > 1
    else:
        bad = img >= n
    if bad.any():
        y, x = np.argwhere(bad)[0]
        allowed = "0/1 or 0/255" if mask else f"0..{n - 1}"
        raise EvaluateError(
            f"{path}: value {int(img[y, x])} at pixel ({x}, {y}); this label set has {allowed}"
        )
    return img


def _frames(dataset: Path) -> dict[str, dict[str, Any]]:
    if not (dataset / "manifest.jsonl").is_file():
        raise EvaluateError(f"{dataset}: not a dataset (no manifest.jsonl)")
    frames = read_manifest(dataset)
    if not frames:
        raise EvaluateError(f"{dataset}: the manifest lists no complete frame")
    return frames


def found_sets(predictions: Path, required: bool = True) -> list[str]:
    """The label sets ``predictions`` holds a folder of PNGs for, in ``SETS`` order
    (none is an error where ``required``)."""
    if not predictions.is_dir():
        raise EvaluateError(f"{predictions}: no such folder of predictions")
    sets = [s for s in SETS if any((predictions / s).glob("*.png"))]
    if not sets and required:
        raise EvaluateError(
            f"{predictions}: no predictions: expected PNGs in one of its folders "
            f"{', '.join(SETS)}, named like the dataset's frames, or instances.json"
        )
    return sets


def evaluate(
    dataset: Path,
    predictions: Path,
    sets: list[str] | None = None,
    tolerance: float = 2.0,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, SetResult]:
    """Score the predictions (module docstring); per set its ``SetResult``."""
    frames = _frames(dataset)
    chosen = sets or found_sets(predictions)
    for s in chosen:
        if s not in SETS:
            raise EvaluateError(f"--sets: {s!r} is not a label set; allowed: {', '.join(SETS)}")
    results = {s: _empty(s) for s in chosen}
    for s in chosen:  # predictions of frames the dataset does not have
        files = list((predictions / s).glob("*.png"))
        stray = sorted(p.name for p in files if p.stem not in frames)
        results[s].unmatched = len(stray)
        if stray and len(stray) == len(files):
            raise EvaluateError(
                f"{predictions / s / stray[0]}: no frame {Path(stray[0]).stem!r} in {dataset}; "
                f"the predictions of {s!r} share no frame with the dataset"
            )
    # the truth a frame's scores read: the sets scored, and what the breakdowns need
    needs = {*chosen, "damage_state", "ignore"}
    if needs & set(IGNORED):
        needs |= {"crack_width", "damage"}
    for i, (frame, entry) in enumerate(frames.items()):
        todo = [s for s in chosen if (predictions / s / f"{frame}.png").is_file()]
        for s in chosen:
            if s not in todo:
                results[s].missing.append(frame)
        if todo:
            truth = read_labels(dataset, entry, needs)
            gsd = _gsd_mm(dataset, entry)
            groups = {g: str(entry[g]) for g in FRAME_GROUPS}
            for s in todo:
                r = results[s]
                n = len(r.classes)
                t = truth[s]
                p = _read_prediction(predictions / s / f"{frame}.png", t.shape, n, s in MASKS)
                ignore = s in IGNORED and "ignore" in truth
                _score_frame(r, groups, t, p, truth, gsd, ignore, tolerance)
        if progress is not None:
            progress(i + 1, len(frames))
    if all(r.frames == 0 for r in results.values()):
        first = chosen[0]
        raise EvaluateError(
            f"{predictions / first}: no prediction is named like a frame of {dataset} "
            f"(e.g. {next(iter(frames))}.png)"
        )
    return results


#: image files a folder of masks from outside rastergen may hold
MASK_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _images(folder: Path) -> dict[str, Path]:
    return {
        p.stem: p
        for p in sorted(folder.iterdir())
        if p.is_file() and p.suffix.lower() in MASK_SUFFIXES
    }


def evaluate_masks(
    truth: Path, predictions: Path, name: str = "crack", tolerance: float = 2.0
) -> dict[str, SetResult]:
    """Score binary predictions against masks from outside rastergen: ``truth`` is a
    folder of masks as public crack datasets ship them (PNG, JPEG, BMP or TIFF; a pixel
    is positive above grey level 127, so JPEG noise does not count), ``predictions``
    holds ``<name>/<stem>.png`` or ``<stem>.png`` per mask (0/1 or 0/255), matched by
    file stem. The same scores, tolerant score, confidence intervals and false-alarm
    rate as on a dataset, without the breakdowns a dataset's metadata gives."""
    if not truth.is_dir():
        raise EvaluateError(f"{truth}: no such folder of masks")
    masks = _images(truth)
    if not masks:
        raise EvaluateError(f"{truth}: no masks ({', '.join(MASK_SUFFIXES)} files)")
    if not predictions.is_dir():
        raise EvaluateError(f"{predictions}: no such folder of predictions")
    folder = predictions / name if (predictions / name).is_dir() else predictions
    preds = _images(folder)
    if not set(preds) & set(masks):
        first = next(iter(preds.values()), folder)
        raise EvaluateError(
            f"{first}: no prediction in {folder} is named like a mask of {truth} "
            f"(e.g. {next(iter(masks))}.png)"
        )
    r = SetResult(name, ("background", name), np.zeros((2, 2), np.int64))
    for stem, path in masks.items():
        grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if grey is None:
            raise EvaluateError(f"{path}: not an image")
        t = (grey > 127).astype(np.uint8)
        if stem not in preds:
            r.missing.append(stem)
            continue
        p = _read_prediction(preds[stem], t.shape, 2, True)
        _score_frame(r, {}, t, p, {}, None, False, tolerance)
    return {name: r}


def _empty(s: str) -> SetResult:
    names = class_names(s)
    return SetResult(s, names, np.zeros((len(names), len(names)), np.int64))


def _gsd_mm(dataset: Path, entry: dict[str, Any]) -> np.ndarray | None:
    """(H, W) float64 GSD per pixel in mm (NaN: no surface), from the frame's depth (mm)
    and focal length (px): a pixel at depth z spans z / f."""
    rel = entry["files"].get("depth_mm")
    if rel is None:
        return None
    depth = cv2.imread(str(dataset / rel), cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise EvaluateError(f"{dataset / rel}: missing or not an image")
    gsd = depth.astype(np.float64) / float(entry["camera"]["K"][0][0])
    gsd[depth == 0] = np.nan
    return gsd


def _bins(values: np.ndarray, edges: tuple[float, ...], keep: np.ndarray) -> np.ndarray:
    """(H, W) int64 bin of each value over ``edges`` (the last bin open), -1 where not
    ``keep`` or NaN."""
    out = np.searchsorted(np.asarray(edges), np.nan_to_num(values, nan=-1.0), side="right") - 1
    out[~keep | np.isnan(values)] = -1
    return out.astype(np.int64)


def _false_alarms(r: SetResult, t: np.ndarray, p: np.ndarray, valid: np.ndarray) -> None:
    """A frame whose (valid) truth has no pixel of the mask's class: an undamaged
    surface, where every predicted pixel is a false alarm."""
    if (t[valid] > 0).any():
        return
    alarms = int((p[valid] > 0).sum())
    r.clean_frames += 1
    r.clean_alarms += alarms > 0
    r.clean_pixels += int(valid.sum())
    r.clean_alarm_pixels += alarms


def _score_frame(
    r: SetResult,
    groups: dict[str, str],
    t: np.ndarray,
    p: np.ndarray,
    truth: dict[str, np.ndarray],
    gsd: np.ndarray | None,
    ignore: bool,
    tolerance: float,
) -> None:
    """Add one frame's prediction ``p`` of set ``r`` against truth ``t`` to every
    breakdown (``groups``: the frame's value of each frame-level one); ``ignore``: leave
    out the truth's unresolvable crack pixels."""
    n = len(r.classes)
    valid = truth["ignore"] == 0 if ignore else np.ones(t.shape, bool)
    r.ignored += int((~valid).sum())
    c = confusion(t, p, n, np.where(valid, 0, -1), 1)[0]
    r.all += c
    r.frames += 1
    r.per_frame.append(c)
    for g, value in groups.items():
        r.add(g, value, c)
    state = truth.get("damage_state")
    if state is not None:
        by = confusion(t, p, n, np.where(valid, state.astype(np.int64), -1), len(STATE_NAMES))
        for k, name in enumerate(STATE_NAMES):
            if by[k].any():
                r.add("damage_state", name, by[k])
    if gsd is not None:
        by = confusion(t, p, n, _bins(gsd, GSD_BINS_MM, valid), len(GSD_BINS_MM))
        for k, name in enumerate(gsd_bin_names()):
            if by[k].any():
                r.add("gsd", name, by[k])
        width = truth.get("crack_width")
        if width is not None and r.name in IGNORED:
            crack = truth["damage"] == MASKS["crack"]
            px = width.astype(np.float64) / 1000 / gsd  # the crack's width in pixels
            by = confusion(t, p, n, _bins(px, WIDTH_BINS_PX, valid & crack), len(WIDTH_BINS_PX))
            for k, name in enumerate(width_bin_names()):
                if by[k].any():
                    r.add("crack_width", name, by[k])
    if r.name in MASKS:
        one = Tolerant()
        one.add(t & valid, p & valid, tolerance)
        r.per_frame_tolerant.append((one.predicted, one.predicted_near, one.truth, one.truth_near))
        _false_alarms(r, t, p, valid)
        for key in ("all", *(f"{g}={v}" for g, v in groups.items())):
            r.tolerant.setdefault(key, Tolerant())
            r.tolerant[key] += one


def metrics(results: dict[str, SetResult], tolerance: float) -> dict[str, Any]:
    """The JSON of ``metrics.json``: per set its scores overall, per breakdown, the
    tolerant scores of masks, and the frames scored and missing."""
    out: dict[str, Any] = {
        "tolerance_px": tolerance,
        "gsd_bins_mm": list(GSD_BINS_MM),
        "crack_width_bins_px": list(WIDTH_BINS_PX),
        "sets": {},
    }
    for s, r in results.items():
        entry: dict[str, Any] = {
            "frames": r.frames,
            "missing": len(r.missing),
            "missing_frames": r.missing[:20],
            "ignored_pixels": r.ignored,
            "unmatched_predictions": r.unmatched,
            "all": scores(r.all, r.classes),
            "confusion": r.all.tolist(),
            "classes": list(r.classes),
            "by": {
                kind: {value: scores(group[value], r.classes) for value in _ordered(kind, group)}
                for kind, group in r.groups.items()
            },
        }
        if r.tolerant:
            entry["tolerant"] = {k: t.scores() for k, t in sorted(r.tolerant.items())}
        tol = np.asarray(r.per_frame_tolerant, np.int64) if r.per_frame_tolerant else None
        if r.per_frame:
            entry["ci95"] = bootstrap_ci(np.stack(r.per_frame), r.classes, tol)
        if r.name in MASKS:
            entry["false_alarms"] = {  # on frames whose truth shows none of the class
                "clean_frames": r.clean_frames,
                "frames_with_an_alarm": r.clean_alarms,
                "frame_rate": r.clean_alarms / r.clean_frames if r.clean_frames else None,
                "pixel_rate": (r.clean_alarm_pixels / r.clean_pixels if r.clean_pixels else None),
            }
        out["sets"][s] = entry
    return out


def _ordered(kind: str, group: dict[str, np.ndarray]) -> list[str]:
    """A breakdown's values in their natural order: damage states and GSD bins as
    defined, splits, buildings and plan kinds by name."""
    order = {
        "damage_state": STATE_NAMES,
        "gsd": gsd_bin_names(),
        "crack_width": width_bin_names(),
    }.get(kind)
    if order is None:
        return sorted(group)
    return [v for v in order if v in group]


def _json_safe(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def iter_rows(result: dict[str, Any]) -> Iterator[tuple[str, str, dict[str, Any]]]:
    """(breakdown, value, scores) of one set's ``metrics`` entry: ``all`` first."""
    yield "all", "", result["all"]
    for kind, group in result["by"].items():
        for value, s in group.items():
            yield kind, value, s


def to_json(m: dict[str, Any]) -> str:
    return json.dumps(_json_safe(m), indent=1, sort_keys=False) + "\n"

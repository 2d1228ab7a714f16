"""``rastergen baseline``: a reference predictor that needs no trained weights, to run
the evaluation loop end to end. It is a baseline, not the paper's network:

* **cracks**: a classical detector on the RGB image alone. ``frangi``: the Frangi
  vesselness of dark ridges (the Hessian of the grey image at scales ``SIGMAS``
  pixels, eigenvalues ``l1 <= l2``; a pixel is a ridge where ``l2 > 0`` and large
  against ``l1``), thresholded at ``threshold`` of its maximum per frame (default
  0.15); ``blackhat``: the morphological black-hat (closing minus image) with a 7 px
  square, thresholded at ``threshold`` grey levels (default 25). Both keep connected
  pieces of at least ``MIN_PIXELS`` pixels.
* **damage states**: the majority class. Every pixel of a column, beam or wall (the
  components that carry a damage state) is predicted the damage state that holds most
  component pixels in the dataset's training split (its manifest's pixel counts),
  everything else ``not_a_component``. Which pixels those are comes from the truth's
  ``component_class`` image: this baseline is given a perfect component segmentation,
  and says so in its ``baseline.json``.

It writes ``OUT/crack/<frame>.png`` (0/1) and ``OUT/damage_state/<frame>.png``, the
layout ``rastergen evaluate`` reads.
"""

from __future__ import annotations

import json
from collections import Counter
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy import ndimage

from rastergen.dataset.folder import read_labels, read_manifest, write_text
from rastergen.dataset.writer import atomic_write
from rastergen.errors import ConfigError
from rastergen.labels import DAMAGE_STATE, ComponentClass

SIGMAS = (1.0, 1.5, 2.0)  # Frangi scales, pixels
MIN_PIXELS = 8  # smallest crack piece kept
DETECTORS = {"frangi": 0.15, "blackhat": 25.0}  # detector -> default threshold
#: the component classes that carry a damage state (``rastergen.damage``): the rest
#: (openings, slabs, parapets, balconies) are ``not_a_component`` in ``damage_state``
ASSESSED = (int(ComponentClass.COLUMN), int(ComponentClass.BEAM), int(ComponentClass.WALL))


def frangi_dark(grey: np.ndarray, sigmas: tuple[float, ...] = SIGMAS) -> np.ndarray:
    """(H, W) float32 Frangi vesselness of dark ridges of ``grey`` (float, 0-1), the
    maximum over ``sigmas`` (beta 0.5; c half the largest Hessian norm per scale)."""
    g = grey.astype(np.float64)
    out = np.zeros(g.shape, np.float64)
    for s in sigmas:
        # scale-normalised second derivatives
        hxx = ndimage.gaussian_filter(g, s, order=(0, 2)) * s * s
        hyy = ndimage.gaussian_filter(g, s, order=(2, 0)) * s * s
        hxy = ndimage.gaussian_filter(g, s, order=(1, 1)) * s * s
        root = np.sqrt((hxx - hyy) ** 2 + 4 * hxy**2)
        a = (hxx + hyy + root) / 2  # the larger eigenvalue
        b = (hxx + hyy - root) / 2  # the smaller
        l1 = np.where(np.abs(a) < np.abs(b), a, b)  # |l1| <= |l2|
        l2 = np.where(np.abs(a) < np.abs(b), b, a)
        rb2 = (l1 / np.where(l2 == 0, 1e-12, l2)) ** 2
        s2 = l1**2 + l2**2
        c = max(np.sqrt(s2.max()) / 2, 1e-12)
        v = np.exp(-rb2 / (2 * 0.5**2)) * (1 - np.exp(-s2 / (2 * c * c)))
        v[l2 <= 0] = 0  # a dark line: the curvature across it is positive
        out = np.maximum(out, v)
    return out.astype(np.float32)


def detect_cracks(
    rgb: np.ndarray, detector: str = "frangi", threshold: float | None = None
) -> np.ndarray:
    """(H, W) uint8 0/1 crack mask of an RGB (uint8) image."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    t = DETECTORS[detector] if threshold is None else threshold
    if detector == "frangi":
        v = frangi_dark(grey / 255.0)
        found = v > t * max(float(v.max()), 1e-12) if v.max() > 0 else np.zeros(v.shape, bool)
    else:
        hat = cv2.morphologyEx(grey, cv2.MORPH_BLACKHAT, np.ones((7, 7), np.uint8))
        found = hat > t
    n, labels, stats, _ = cv2.connectedComponentsWithStats(found.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= MIN_PIXELS
    return np.take(keep, np.asarray(labels, np.int64)).astype(np.uint8)


def majority_state(frames: dict[str, dict[str, Any]]) -> int:
    """The ``damage_state`` label id holding most component pixels in the training
    frames (all frames if none is in ``train``)."""
    train = [e for e in frames.values() if e.get("split") == "train"] or list(frames.values())
    counts: Counter[str] = Counter()
    for e in train:
        for name, n in e.get("pixels", {}).get("damage_state", {}).items():
            if name != "not_a_component":
                counts[name] += n
    if not counts:
        raise ConfigError(["the dataset's manifest counts no component pixel (its 'pixels')"])
    name = max(sorted(counts), key=lambda k: counts[k])
    return DAMAGE_STATE.by_name(name).id


def run_baseline(
    dataset: Path, out: Path, detector: str = "frangi", threshold: float | None = None
) -> dict[str, Any]:
    """Write the baseline's predictions for every frame of ``dataset`` into ``out``;
    returns what ``baseline.json`` records."""
    if detector not in DETECTORS:
        raise ConfigError([f"--detector: {detector!r}; allowed: {', '.join(DETECTORS)}"])
    if not (dataset / "manifest.jsonl").is_file():
        raise ConfigError([f"{dataset}: not a dataset (no manifest.jsonl)"])
    frames = read_manifest(dataset)
    state = majority_state(frames)
    for name in ("crack", "damage_state"):
        (out / name).mkdir(parents=True, exist_ok=True)
    for frame, entry in frames.items():
        rgb = cv2.imread(str(dataset / entry["files"]["rgb"]), cv2.IMREAD_COLOR)
        if rgb is None:
            raise ConfigError([f"{entry['files']['rgb']}: missing or not an image"])
        crack = detect_cracks(cv2.cvtColor(rgb, cv2.COLOR_BGR2RGB), detector, threshold)
        classes = read_labels(dataset, entry, ("component_class",))["component_class"]
        assessed = np.isin(classes, ASSESSED)
        ds = np.where(assessed, state, 0).astype(np.uint8)
        for name, image in (("crack", crack), ("damage_state", ds)):
            ok, data = cv2.imencode(".png", image)
            if not ok:
                raise OSError(f"{frame}: could not encode its {name} prediction")
            atomic_write(
                out / name / f"{frame}.png", partial(Path.write_bytes, data=data.tobytes())
            )
    info = {
        "predictor": "rastergen baseline (no trained weights; not the paper's network)",
        "crack": {
            "detector": detector,
            "threshold": DETECTORS[detector] if threshold is None else threshold,
        },
        "damage_state": {
            "majority": DAMAGE_STATE.labels[state].name,
            "component_pixels": "columns, beams and walls of the truth's component_class "
            "(a perfect component segmentation)",
        },
        "frames": len(frames),
    }
    write_text(out / "baseline.json", json.dumps(info, indent=1) + "\n")
    return info

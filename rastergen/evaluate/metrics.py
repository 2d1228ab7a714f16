"""Segmentation scores from confusion matrices, and the boundary-tolerant mask score.

A confusion matrix ``C`` (n x n, int64) counts pixels by (truth, prediction): ``C[t, p]``.
From it, per class ``c``:

* ``tp = C[c, c]``, ``fp = sum(C[:, c]) - tp``, ``fn = sum(C[c, :]) - tp``;
* IoU ``tp / (tp + fp + fn)``, precision ``tp / (tp + fp)``, recall ``tp / (tp + fn)``,
  F1 ``2 tp / (2 tp + fp + fn)``; ``None`` where the denominator is 0 (a class neither in
  the truth nor predicted has no IoU, rather than 0 or 1);
* mean IoU over the classes that have one; frequency-weighted IoU, each class's IoU
  weighted by its share of the truth's pixels; pixel accuracy ``trace(C) / sum(C)``.

The tolerant score of a binary mask (cracks, as crack-detection papers score them): a
predicted pixel is right if a true pixel lies within ``k`` pixels of it (Euclidean), a
true pixel is found if a predicted one lies within ``k`` of it. Precision and recall
count those, F1 combines them. ``k = 0`` gives the strict pixel scores.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np


def confusion(
    truth: np.ndarray, pred: np.ndarray, n: int, bins: np.ndarray | None = None, nbins: int = 1
) -> np.ndarray:
    """(nbins, n, n) int64 counts of (bin, truth, prediction) over the pixels; ``bins``
    (same shape, values 0..nbins-1, or -1 for pixels left out) splits the pixels."""
    t = truth.astype(np.int64, copy=False).ravel()
    p = pred.astype(np.int64, copy=False).ravel()
    key = t * n + p
    if bins is None:
        counts = np.bincount(key, minlength=n * n)
        return counts.reshape(1, n, n)
    b = bins.astype(np.int64, copy=False).ravel()
    if b.size and b.max() >= nbins:
        raise ValueError(f"bin {int(b.max())} of {nbins} bins")
    keep = b >= 0
    counts = np.bincount(b[keep] * (n * n) + key[keep], minlength=nbins * n * n)
    return counts.reshape(nbins, n, n)


def _ratio(a: float, b: float) -> float | None:
    return None if b == 0 else a / b


def scores(c: np.ndarray, names: tuple[str, ...]) -> dict[str, Any]:
    """The scores of confusion matrix ``c`` (module docstring), per class by name."""
    c = np.asarray(c, np.int64)
    tp = np.diag(c).astype(np.float64)
    fp = c.sum(axis=0) - tp
    fn = c.sum(axis=1) - tp
    total = float(c.sum())
    per: dict[str, dict[str, Any]] = {}
    ious: list[float] = []
    fw = 0.0
    for i, name in enumerate(names):
        iou = _ratio(tp[i], tp[i] + fp[i] + fn[i])
        per[name] = {
            "iou": iou,
            "precision": _ratio(tp[i], tp[i] + fp[i]),
            "recall": _ratio(tp[i], tp[i] + fn[i]),
            "f1": _ratio(2 * tp[i], 2 * tp[i] + fp[i] + fn[i]),
            "truth_pixels": int(tp[i] + fn[i]),
            "predicted_pixels": int(tp[i] + fp[i]),
        }
        if iou is not None:
            ious.append(iou)
            fw += (tp[i] + fn[i]) / total * iou if total else 0.0
    return {
        "pixels": int(total),
        "accuracy": _ratio(float(tp.sum()), total),
        "mean_iou": float(np.mean(ious)) if ious else None,
        "fw_iou": fw if total else None,
        "classes": per,
    }


@dataclass
class Tolerant:
    """Counts of the tolerant mask score, summed over frames."""

    predicted: int = 0  # predicted positives
    predicted_near: int = 0  # of them, within k of a true positive
    truth: int = 0  # true positives
    truth_near: int = 0  # of them, within k of a predicted positive

    def add(self, truth: np.ndarray, pred: np.ndarray, k: float) -> None:
        t, p = truth > 0, pred > 0
        self.predicted += int(p.sum())
        self.truth += int(t.sum())
        self.predicted_near += int((p & near(t, k)).sum())
        self.truth_near += int((t & near(p, k)).sum())

    def __iadd__(self, other: Tolerant) -> Tolerant:
        self.predicted += other.predicted
        self.predicted_near += other.predicted_near
        self.truth += other.truth
        self.truth_near += other.truth_near
        return self

    def scores(self) -> dict[str, Any]:
        precision = _ratio(self.predicted_near, self.predicted)
        recall = _ratio(self.truth_near, self.truth)
        f1 = None
        if precision is not None and recall is not None and precision + recall > 0:
            f1 = 2 * precision * recall / (precision + recall)
        return {
            "precision": precision,
            "recall": recall,
            "f1": f1,
            "truth_pixels": self.truth,
            "predicted_pixels": self.predicted,
        }


def near(mask: np.ndarray, k: float) -> np.ndarray:
    """Pixels within Euclidean distance ``k`` of a pixel of ``mask`` (``mask`` included)."""
    if k <= 0 or not mask.any():
        return mask.copy()
    # distance of every pixel to the nearest mask pixel (the exact Euclidean transform)
    dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return dist <= k + 1e-6


#: the bootstrap of the confidence intervals: resamples and seed (a fixed protocol, so
#: that two evaluations of the same predictions give the same intervals)
BOOTSTRAP = 1000
SEED = 0


def bootstrap_ci(
    frames: np.ndarray,
    names: tuple[str, ...],
    tolerant: np.ndarray | None = None,
    level: float = 0.95,
) -> dict[str, Any]:
    """95 % percentile intervals of the scores over frames: ``frames`` (F, n, n) holds
    each frame's confusion; ``BOOTSTRAP`` resamples of the F frames with replacement
    (seed ``SEED``) give the scores' spread. ``tolerant`` (F, 4): each frame's tolerant
    counts (predicted, predicted near, truth, truth near). Returns, per score, [low,
    high] (None where a resample has no score)."""
    f = len(frames)
    if f == 0:
        return {}
    rng = np.random.default_rng(SEED)
    picks = rng.integers(0, f, (BOOTSTRAP, f))
    weights = np.zeros((BOOTSTRAP, f), np.float64)
    np.add.at(weights, (np.arange(BOOTSTRAP)[:, None], picks), 1.0)
    n = frames.shape[1]
    c = (weights @ frames.reshape(f, n * n).astype(np.float64)).reshape(BOOTSTRAP, n, n)
    tp = np.einsum("bii->bi", c)
    fp = c.sum(axis=1) - tp
    fn = c.sum(axis=2) - tp
    with np.errstate(divide="ignore", invalid="ignore"):
        iou = tp / (tp + fp + fn)
        f1 = 2 * tp / (2 * tp + fp + fn)
    lo, hi = 100 * (1 - level) / 2, 100 * (1 + level) / 2

    def interval(x: np.ndarray) -> list[float] | None:
        x = x[np.isfinite(x)]
        if len(x) < BOOTSTRAP:  # some resample has no score: no interval
            return None
        return [float(np.percentile(x, lo)), float(np.percentile(x, hi))]

    out: dict[str, Any] = {
        "level": level,
        "resamples": BOOTSTRAP,
        "seed": SEED,
        "mean_iou": interval(np.nanmean(np.where(np.isfinite(iou), iou, np.nan), axis=1)),
        "iou": {name: interval(iou[:, i]) for i, name in enumerate(names)},
        "f1": {name: interval(f1[:, i]) for i, name in enumerate(names)},
    }
    if tolerant is not None:
        t = weights @ tolerant.astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            p, r = t[:, 1] / t[:, 0], t[:, 3] / t[:, 2]
            out["tolerant_f1"] = interval(2 * p * r / (p + r))
    return out

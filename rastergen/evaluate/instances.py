"""Instance predictions as a COCO results JSON, scored with pycocotools' ``COCOeval``
against the dataset's COCO instances (``rastergen.dataset.coco``).

``PREDICTIONS/instances.json`` is a COCO results list: per detected component
``image_id`` (the image ids of ``rastergen export``: the frames in manifest order, from
1), ``category_id`` (the ``component`` label ids: wall 1 ... balcony 6), ``segmentation``
(COCO RLE) and ``score``. The scores are COCO's: AP over IoU 0.50:0.95, AP50, AP75, AP of
small, medium and large objects, AR at 100 detections, over every frame and per plan
kind (UAV survey against ground photos: the paper's acquisition strategies).
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

from rastergen.dataset.coco import coco_instances
from rastergen.errors import EnvironmentProblem
from rastergen.evaluate.run import EvaluateError

#: the names of COCOeval.stats, in its order
STATS = (
    "AP",
    "AP50",
    "AP75",
    "AP_small",
    "AP_medium",
    "AP_large",
    "AR_1",
    "AR_10",
    "AR_100",
    "AR_small",
    "AR_medium",
    "AR_large",
)


def _results(path: Path, images: set[int], categories: set[int]) -> list[dict[str, Any]]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise EvaluateError(f"{path}: not a JSON file ({err})") from None
    if not isinstance(data, list):
        raise EvaluateError(f"{path}: a COCO results file is a list of detections")
    for i, d in enumerate(data):
        where = f"{path}: detection {i}"
        if not isinstance(d, dict):
            raise EvaluateError(f"{where}: not an object")
        for key in ("image_id", "category_id", "segmentation", "score"):
            if key not in d:
                raise EvaluateError(f"{where}: no {key!r}")
        if d["image_id"] not in images:
            raise EvaluateError(
                f"{where}: image_id {d['image_id']!r}; the dataset's are 1..{len(images)} "
                "(rastergen export's, the frames in manifest order)"
            )
        if d["category_id"] not in categories:
            raise EvaluateError(
                f"{where}: category_id {d['category_id']!r}; allowed: {sorted(categories)}"
            )
        seg = d["segmentation"]
        if not (isinstance(seg, dict) and "counts" in seg and "size" in seg):
            raise EvaluateError(f"{where}: segmentation is not a COCO RLE (size, counts)")
    return data


def score_instances(dataset: Path, path: Path) -> dict[str, Any]:
    """COCOeval's segm scores of the results at ``path``, overall and per plan kind."""
    try:
        from pycocotools.coco import COCO
        from pycocotools.cocoeval import COCOeval
    except ImportError:
        raise EnvironmentProblem(
            "scoring instances needs pycocotools: pip install 'rastergen[coco]'"
        ) from None
    gt_data = coco_instances(dataset)
    images = {im["id"] for im in gt_data["images"]}
    categories = {c["id"] for c in gt_data["categories"]}
    results = _results(path, images, categories)
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):
        gt = COCO()
        gt.dataset = gt_data
        gt.createIndex()
        dt = gt.loadRes(results) if results else None
    out: dict[str, Any] = {"detections": len(results), "images": len(images)}
    kinds: dict[str, list[int]] = {}
    for im in gt_data["images"]:
        kinds.setdefault(im["kind"], []).append(im["id"])
    for name, ids in [("all", sorted(images)), *sorted(kinds.items())]:
        if dt is None:
            out[name] = dict.fromkeys(STATS, 0.0)
            continue
        with contextlib.redirect_stdout(quiet):
            e = COCOeval(gt, dt, "segm")
            e.params.imgIds = ids
            e.evaluate()
            e.accumulate()
            e.summarize()
        # COCOeval gives -1 where a score has no object (no large objects, say)
        out[name] = {k: (None if v < 0 else float(v)) for k, v in zip(STATS, e.stats, strict=True)}
    return out

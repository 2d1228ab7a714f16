"""A dataset's labels as COCO instances and COCO panoptic, the formats detection and
segmentation code already reads (``rastergen export``).

**Instances** (``coco_instances.json``): one image per frame (``file_name`` its RGB file,
relative to the dataset folder; ``frame``, ``building``, ``split`` and ``kind`` beside
the COCO keys) and one annotation per building component a frame shows. Its category
is the component's class in the paper's key (the ``component`` label set: wall, column,
beam, window, frame, balcony; category id = label id), its mask the frame's pixels of
that instance id as compressed RLE (COCO's own encoding, exact: no polygon
approximation), with ``bbox`` ``[x, y, w, h]`` and ``area`` in pixels, ``iscrowd`` 0,
and the component's ``instance_id``, ``name`` and ``damage_state`` (DS 0-3, or null
where not assessed) from the building's instance table
(``rastergen.dataset.instances``).

**Panoptic** (``coco_panoptic.json`` and ``panoptic/<frame>.png``): every pixel is one
segment. Things are the building's components (their instance ids, the categories
above); stuff is every ``scene`` class that is not the building (sky, ground, road,
sidewalk, curb, marking, neighbour, tree, pole, cable, vehicle, fixture), one segment
per class and frame, category ``STUFF_OFFSET`` + its scene id (sky: ``scene`` 0). The
PNG holds ``id = R + 256 G + 256^2 B`` per pixel; a stuff segment's id is
``STUFF_SEGMENT`` + its scene id. ``panoptic_quality`` scores a panoptic prediction
against it (PQ, SQ, RQ: segments matched at IoU > 0.5 within a category).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rastergen.dataset.folder import read_labels, read_manifest, write_text
from rastergen.dataset.writer import atomic_write
from rastergen.errors import ConfigError
from rastergen.labels import COMPONENT, SCENE, SceneClass

STUFF_OFFSET = 100  # stuff category id = STUFF_OFFSET + scene id
STUFF_SEGMENT = 60000  # a stuff segment's id in the panoptic PNG = STUFF_SEGMENT + scene id


def rle_encode(mask: np.ndarray) -> dict[str, Any]:
    """COCO's compressed RLE of a 2-D 0/1 mask: runs in column-major order, zeros first,
    each run (from the third on, as the difference to the run two before) written in
    5-bit groups as characters from '0' (``pycocotools.mask.encode`` gives the same)."""
    h, w = mask.shape
    flat = np.asarray(mask, bool).ravel(order="F")
    edges = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [flat.size]])
    runs = np.diff(bounds).tolist()
    if flat.size and flat[0]:  # the counts start with a run of zeros
        runs = [0, *runs]
    chars: list[str] = []
    for i, run in enumerate(runs):
        x = int(run) - (int(runs[i - 2]) if i > 2 else 0)
        more = True
        while more:
            c = x & 0x1F
            x >>= 5  # arithmetic shift: negative differences end at -1
            more = x != -1 if c & 0x10 else x != 0
            if more:
                c |= 0x20
            chars.append(chr(c + 48))
    return {"size": [int(h), int(w)], "counts": "".join(chars)}


def _bbox(mask: np.ndarray) -> list[int]:
    ys, xs = np.nonzero(mask)
    return [
        int(xs.min()),
        int(ys.min()),
        int(xs.max() - xs.min() + 1),
        int(ys.max() - ys.min() + 1),
    ]


def _tables(dataset: Path) -> dict[str, dict[int, dict[str, Any]]]:
    """Per building id its instance table by id."""
    out = {}
    for path in sorted((dataset / "buildings").glob("b*.json")):
        record = json.loads(path.read_text(encoding="utf-8"))
        if "instances" not in record:
            raise ConfigError(
                [f"{path}: no instance table; the dataset predates it: generate it again"]
            )
        out[record["id"]] = {e["id"]: e for e in record["instances"]}
    return out


def _frames(dataset: Path, split: str | None) -> list[tuple[str, dict[str, Any]]]:
    if not (dataset / "manifest.jsonl").is_file():
        raise ConfigError([f"{dataset}: not a dataset (no manifest.jsonl)"])
    frames = [(f, e) for f, e in read_manifest(dataset).items() if split in (None, e["split"])]
    if not frames:
        splits = sorted({e["split"] for e in read_manifest(dataset).values()})
        raise ConfigError([f"--split: {split!r} has no frame; the dataset's splits: {splits}"])
    return frames


def _image(i: int, frame: str, entry: dict[str, Any]) -> dict[str, Any]:
    cam = entry["camera"]
    return {
        "id": i,
        "file_name": entry["files"]["rgb"],
        "width": cam["width"],
        "height": cam["height"],
        "frame": frame,
        "building": entry["building"],
        "split": entry["split"],
        "kind": entry["kind"],
    }


def thing_categories() -> list[dict[str, Any]]:
    return [
        {
            "id": lab.id,
            "name": lab.name,
            "supercategory": "component",
            "isthing": 1,
            "color": list(lab.color),
        }
        for lab in COMPONENT.labels[1:]
    ]


def stuff_categories() -> list[dict[str, Any]]:
    out = []
    for lab in SCENE.labels:
        if lab.id == SceneClass.BUILDING:
            continue
        name = "sky" if lab.id == SceneClass.NONE else lab.name
        out.append(
            {
                "id": STUFF_OFFSET + lab.id,
                "name": name,
                "supercategory": "context",
                "isthing": 0,
                "color": list(lab.color) if lab.id else [135, 190, 235],
            }
        )
    return out


def _components(
    labels: dict[str, np.ndarray], table: dict[int, dict[str, Any]]
) -> Iterator[tuple[int, dict[str, Any], np.ndarray]]:
    """(instance id, table entry, mask) of every component the frame shows."""
    instance, scene = labels["instance"], labels["scene"]
    ids = np.unique(instance[scene == SceneClass.BUILDING])
    for iid in ids.tolist():
        entry = table.get(int(iid))
        if entry is None or "component_id" not in entry:
            continue
        yield int(iid), entry, instance == iid


def _annotation(
    k: int, image_id: int, iid: int, e: dict[str, Any], mask: np.ndarray
) -> dict[str, Any]:
    return {
        "id": k,
        "image_id": image_id,
        "category_id": e["component_id"],
        "segmentation": rle_encode(mask),
        "area": int(mask.sum()),
        "bbox": _bbox(mask),
        "iscrowd": 0,
        "instance_id": iid,
        "name": e["name"],
        "damage_state": e.get("damage_state"),
    }


def _convert(
    dataset: Path, split: str | None, instances: bool, panoptic: Path | None
) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """One pass over the frames (each frame's labels read once): the COCO instances
    JSON where ``instances``, and where ``panoptic`` is a folder the panoptic JSON, its
    PNGs written into ``panoptic/panoptic/``."""
    tables = _tables(dataset)
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    segments: list[dict[str, Any]] = []
    if panoptic is not None:
        (panoptic / "panoptic").mkdir(parents=True, exist_ok=True)
    for i, (frame, entry) in enumerate(_frames(dataset, split), start=1):
        images.append(_image(i, frame, entry))
        labels = read_labels(dataset, entry, ("instance", "scene"))
        comps = list(_components(labels, tables[entry["building"]]))
        if instances:
            for iid, e, mask in comps:
                annotations.append(_annotation(len(annotations) + 1, i, iid, e, mask))
        if panoptic is not None:
            seg, info = panoptic_ids(labels, comps)
            rgb = cv2.cvtColor(ids_to_rgb(seg), cv2.COLOR_RGB2BGR)
            ok, data = cv2.imencode(".png", rgb)
            if not ok:
                raise OSError(f"{frame}: could not encode its panoptic PNG")
            path = panoptic / "panoptic" / f"{frame}.png"
            atomic_write(path, partial(Path.write_bytes, data=data.tobytes()))
            segments.append({"image_id": i, "file_name": f"{frame}.png", "segments_info": info})
    head = {
        "info": {"description": f"rastergen dataset {dataset.name}", "version": "1.0"},
        "licenses": [],
        "images": images,
    }
    things = [{k: c[k] for k in ("id", "name", "supercategory")} for c in thing_categories()]
    return (
        {**head, "annotations": annotations, "categories": things} if instances else None,
        {**head, "annotations": segments, "categories": thing_categories() + stuff_categories()}
        if panoptic is not None
        else None,
    )


def coco_instances(dataset: Path, split: str | None = None) -> dict[str, Any]:
    """The COCO instances JSON of ``dataset`` (module docstring)."""
    data, _ = _convert(dataset, split, True, None)
    assert data is not None
    return data


def panoptic_ids(
    labels: dict[str, np.ndarray], comps: list[tuple[int, dict[str, Any], np.ndarray]]
) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """(H, W) uint32 segment ids of a frame and its ``segments_info``; ``comps``: the
    frame's components (``_components``)."""
    scene, instance = labels["scene"], labels["instance"]
    seg = (STUFF_SEGMENT + scene.astype(np.uint32)).astype(np.uint32)
    info: list[dict[str, Any]] = []
    for iid, e, mask in comps:
        seg[mask] = iid
        info.append(
            {
                "id": iid,
                "category_id": e["component_id"],
                "area": int(mask.sum()),
                "bbox": _bbox(mask),
                "iscrowd": 0,
            }
        )
    # building pixels of no component in the table stay void (none exist: a test checks)
    void = (scene == SceneClass.BUILDING) & ~np.isin(instance, [s["id"] for s in info])
    seg[void] = 0
    for sid in np.unique(scene).tolist():
        if sid == SceneClass.BUILDING:
            continue
        mask = seg == STUFF_SEGMENT + sid
        info.append(
            {
                "id": STUFF_SEGMENT + sid,
                "category_id": STUFF_OFFSET + sid,
                "area": int(mask.sum()),
                "bbox": _bbox(mask),
                "iscrowd": 0,
            }
        )
    return seg, sorted(info, key=lambda s: s["id"])


def ids_to_rgb(seg: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 R, G, B of segment ids (``id = R + 256 G + 256^2 B``)."""
    return np.stack([seg & 255, (seg >> 8) & 255, (seg >> 16) & 255], axis=-1).astype(np.uint8)


def rgb_to_ids(rgb: np.ndarray) -> np.ndarray:
    c = rgb.astype(np.uint32)
    return c[..., 0] + 256 * c[..., 1] + 65536 * c[..., 2]


def export(
    dataset: Path, out: Path, formats: tuple[str, ...], split: str | None = None
) -> list[Path]:
    """Write the ``formats`` (``instances``, ``panoptic``) of ``dataset`` into ``out``."""
    bad = [f for f in formats if f not in ("instances", "panoptic")]
    if bad:
        raise ConfigError([f"--format: {bad[0]!r}; allowed: instances, panoptic"])
    out.mkdir(parents=True, exist_ok=True)
    instances, panoptic = _convert(
        dataset, split, "instances" in formats, out if "panoptic" in formats else None
    )
    written = []
    for name, data in (("coco_instances.json", instances), ("coco_panoptic.json", panoptic)):
        if data is not None:
            write_text(out / name, json.dumps(data) + "\n")
            written.append(out / name)
    return written


def panoptic_quality(
    truth: np.ndarray,
    truth_info: list[dict[str, Any]],
    pred: np.ndarray,
    pred_info: list[dict[str, Any]],
) -> dict[str, float | None]:
    """PQ, SQ and RQ of one panoptic prediction (segment ids and their infos) against
    the truth's: per category, a predicted and a true segment match when their IoU
    exceeds 0.5 (void, id 0, left out of both); PQ = sum of matched IoUs / (TP + FP / 2
    + FN / 2), summed over categories and averaged over those present."""
    cat_t = {s["id"]: s["category_id"] for s in truth_info}
    cat_p = {s["id"]: s["category_id"] for s in pred_info}
    keep = truth != 0
    pairs, counts = np.unique(
        np.stack([truth[keep], pred[keep]]).astype(np.int64), axis=1, return_counts=True
    )
    area_t = dict(zip(*np.unique(truth[keep], return_counts=True), strict=True))
    area_p = dict(zip(*np.unique(pred[pred != 0], return_counts=True), strict=True))
    matched_t: set[int] = set()
    matched_p: set[int] = set()
    iou_sum: dict[int, float] = {}
    for (t, p), n in zip(pairs.T.tolist(), counts.tolist(), strict=True):
        if p == 0 or cat_t.get(t) != cat_p.get(p):
            continue
        iou = n / (area_t[t] + area_p[p] - n)
        if iou > 0.5:
            matched_t.add(t)
            matched_p.add(p)
            iou_sum[cat_t[t]] = iou_sum.get(cat_t[t], 0.0) + iou
    pq, sq, rq = [], [], []
    for c in sorted(set(cat_t.values()) | set(cat_p.values())):
        tp = sum(1 for t in matched_t if cat_t[t] == c)
        fn = sum(1 for t in cat_t if cat_t[t] == c and t in area_t and t not in matched_t)
        fp = sum(1 for p in cat_p if cat_p[p] == c and p in area_p and p not in matched_p)
        if tp + fp + fn == 0:
            continue
        s = iou_sum.get(c, 0.0)
        pq.append(s / (tp + fp / 2 + fn / 2))
        rq.append(tp / (tp + fp / 2 + fn / 2))
        sq.append(s / tp if tp else 0.0)
    if not pq:
        return {"pq": None, "sq": None, "rq": None}
    return {"pq": float(np.mean(pq)), "sq": float(np.mean(sq)), "rq": float(np.mean(rq))}

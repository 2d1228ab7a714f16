"""COCO export and the training loader, against pycocotools and the label files."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.cli import main
from rastergen.dataset.coco import (
    STUFF_OFFSET,
    STUFF_SEGMENT,
    panoptic_quality,
    rgb_to_ids,
    rle_encode,
)
from rastergen.dataset.folder import read_labels, read_manifest
from rastergen.dataset.loader import FrameDataset
from rastergen.labels import SceneClass

mask_api = pytest.importorskip("pycocotools.mask")


def test_rle_is_cocos_own_encoding():
    rng = np.random.default_rng(5)
    cases = [
        np.zeros((7, 9), np.uint8),
        np.ones((7, 9), np.uint8),
        (rng.random((31, 17)) > 0.5).astype(np.uint8),
        (rng.random((64, 96)) > 0.97).astype(np.uint8),  # long runs: multi-character counts
    ]
    big = np.zeros((300, 400), np.uint8)
    big[10:250, 30:390] = 1
    cases.append(big)
    corner = np.zeros((5, 5), np.uint8)
    corner[0, 0] = 1  # the counts start with a zero-length run
    cases.append(corner)
    for m in cases:
        want = mask_api.encode(np.asfortranarray(m))
        got = rle_encode(m)
        assert got["counts"] == want["counts"].decode() and got["size"] == list(want["size"])
        back = mask_api.decode({"size": got["size"], "counts": got["counts"].encode()})
        assert np.array_equal(back, m)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, testbed_dataset) -> Path:
    ground = {"plan": {"kind": "ground", "views": 2}}
    return testbed_dataset(tmp_path_factory.mktemp("coco"), 128, 96, [ground])


@pytest.fixture(scope="module")
def exported(dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("coco-out")
    assert main(["export", str(dataset), "--out", str(out)]) == 0
    return out


pytestmark = pytest.mark.gl


def test_coco_instances_load_in_pycocotools_and_round_trip_the_masks(dataset, exported):
    from pycocotools.coco import COCO

    coco = COCO(str(exported / "coco_instances.json"))
    frames = read_manifest(dataset)
    assert len(coco.getImgIds()) == len(frames) == 8
    table = {
        e["id"]: e
        for e in json.loads((dataset / "buildings" / "b00.json").read_text())["instances"]
    }
    for img in coco.loadImgs(coco.getImgIds()):
        labels = read_labels(dataset, frames[img["frame"]])
        covered = np.zeros(labels["instance"].shape, np.int32)
        anns = coco.loadAnns(coco.getAnnIds(imgIds=img["id"]))
        for a in anns:
            mask = coco.annToMask(a)
            assert np.array_equal(mask, labels["instance"] == a["instance_id"])  # exact
            e = table[a["instance_id"]]
            assert a["category_id"] == e["component_id"] and a["name"] == e["name"]
            assert a["damage_state"] == e.get("damage_state")
            assert a["area"] == int(mask.sum())
            x, y, w, h = a["bbox"]
            ys, xs = np.nonzero(mask)
            assert (x, y, x + w - 1, y + h - 1) == (xs.min(), ys.min(), xs.max(), ys.max())
            covered += mask
        # every pixel of the building is in exactly one annotation
        assert np.array_equal(covered, (labels["scene"] == SceneClass.BUILDING).astype(np.int32))
    cats = {c["name"] for c in coco.loadCats(coco.getCatIds())}
    assert cats == {"wall", "column", "beam", "window", "frame", "balcony"}


def test_coco_panoptic_covers_every_pixel_and_scores_pq_1_against_itself(dataset, exported):
    pan = json.loads((exported / "coco_panoptic.json").read_text())
    frames = read_manifest(dataset)
    cats = {c["id"]: c for c in pan["categories"]}
    images = {i["id"]: i for i in pan["images"]}
    assert len(pan["annotations"]) == len(frames)
    for ann in pan["annotations"]:
        entry = frames[images[ann["image_id"]]["frame"]]
        labels = read_labels(dataset, entry)
        bgr = cv2.imread(str(exported / "panoptic" / ann["file_name"]), cv2.IMREAD_COLOR)
        ids = rgb_to_ids(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
        assert not (ids == 0).any()  # no void: every pixel is a thing or a stuff class
        assert sorted(np.unique(ids).tolist()) == [s["id"] for s in ann["segments_info"]]
        for s in ann["segments_info"]:
            mask = ids == s["id"]
            assert s["area"] == int(mask.sum())
            c = cats[s["category_id"]]
            if c["isthing"]:
                assert np.array_equal(mask, labels["instance"] == s["id"])
            else:
                sid = s["id"] - STUFF_SEGMENT
                assert s["category_id"] == STUFF_OFFSET + sid
                assert np.array_equal(mask, labels["scene"] == sid)
        info = ann["segments_info"]
        assert panoptic_quality(ids, info, ids, info) == {"pq": 1.0, "sq": 1.0, "rq": 1.0}
        # one component's pixels given to another: a true segment unmatched, PQ below 1
        things = [s for s in info if cats[s["category_id"]]["isthing"]]
        assert len(things) >= 2
        worse = ids.copy()
        worse[ids == things[0]["id"]] = things[1]["id"]
        assert panoptic_quality(ids, info, worse, info)["pq"] < 1.0


def test_the_loader_gives_the_files_arrays(dataset):
    ds = FrameDataset(dataset, sets=("component", "damage_state", "crack", "instance"), depth=True)
    frames = read_manifest(dataset)
    assert len(ds) == len(frames) and ds.frames() == list(frames)
    item = ds[3]
    entry = frames[ds.frames()[3]]
    labels = read_labels(dataset, entry)
    for s in ("component", "damage_state", "crack", "instance"):
        assert np.array_equal(item[s], labels[s])
    rgb = cv2.imread(str(dataset / entry["files"]["rgb"]), cv2.IMREAD_COLOR)[..., ::-1]
    assert np.array_equal(item["rgb"], rgb) and item["rgb"].shape == (96, 128, 3)
    depth = cv2.imread(str(dataset / entry["files"]["depth_mm"]), cv2.IMREAD_UNCHANGED)
    assert np.array_equal(item["depth"], depth.astype(np.float32) / 1000)
    assert item["meta"]["frame"] == entry["frame"]
    assert set(np.unique(item["instance"]).tolist()) - {0} <= set(item["instances"])
    ground = FrameDataset(dataset, kind="ground")
    assert len(ground) == 2 and all(e["kind"] == "ground" for e in ground.entries)
    again = pickle.loads(pickle.dumps(ds))  # into a data loader's worker
    assert np.array_equal(again[0]["component"], ds[0]["component"])
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_bad_export_arguments_exit_2(dataset, tmp_path, capsys):
    assert main(["export", str(dataset), "--out", str(tmp_path), "--format", "voc"]) == 2
    assert "--format: 'voc'; allowed: instances, panoptic" in capsys.readouterr().err
    assert main(["export", str(dataset), "--out", str(tmp_path), "--split", "val"]) == 2
    assert "--split: 'val' has no frame; the dataset's splits: ['train']" in capsys.readouterr().err
    with pytest.raises(Exception, match="'walls' is not a label set"):
        FrameDataset(dataset, sets=("walls",))


def test_evaluate_scores_coco_instance_results_with_cocoeval(dataset, exported, tmp_path, capsys):
    gt = json.loads((exported / "coco_instances.json").read_text())
    perfect = [
        {k: a[k] for k in ("image_id", "category_id", "segmentation")} | {"score": 1.0}
        for a in gt["annotations"]
    ]
    pred = tmp_path / "perfect"
    pred.mkdir()
    (pred / "instances.json").write_text(json.dumps(perfect))
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())["instances"]
    assert m["detections"] == len(gt["annotations"])
    assert m["all"]["AP"] == 1.0 and m["all"]["AP50"] == 1.0
    assert set(m) >= {"uav_survey", "ground"} and m["ground"]["AP"] == 1.0
    assert "instances: AP 1.000 (COCO segm)" in capsys.readouterr().err
    assert "| all | 1.000 | 1.000 |" in (tmp_path / "ev" / "report.md").read_text()
    # the ground photos' detections dropped: their recall is 0, the UAV frames' stays 1
    ground = {i["id"] for i in gt["images"] if i["kind"] == "ground"}
    (pred / "instances.json").write_text(
        json.dumps([d for d in perfect if d["image_id"] not in ground])
    )
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev2")]) == 0
    m = json.loads((tmp_path / "ev2" / "metrics.json").read_text())["instances"]
    assert m["uav_survey"]["AP"] == 1.0 and m["ground"]["AR_100"] == 0.0
    assert m["all"]["AR_100"] < 1.0
    bad = [dict(perfect[0], image_id=999)]
    (pred / "instances.json").write_text(json.dumps(bad))
    assert main(["evaluate", str(dataset), str(pred)]) == 2
    assert "detection 0: image_id 999; the dataset's are 1..8" in capsys.readouterr().err

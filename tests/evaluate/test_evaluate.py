"""``rastergen evaluate``: scores against closed forms and known confusions, on a real
generated dataset; bad predictions exit 2 naming the file and the value."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.cli import main
from rastergen.dataset.folder import read_labels, read_manifest
from rastergen.evaluate.metrics import Tolerant, confusion, scores
from rastergen.evaluate.run import class_names

# -- the scores, against closed forms ----------------------------------------------------


def test_scores_of_a_known_confusion():
    c = np.array([[50, 10, 0, 0], [5, 30, 5, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    s = scores(c, ("a", "b", "c", "d"))
    a, b, cc = s["classes"]["a"], s["classes"]["b"], s["classes"]["c"]
    assert a["iou"] == pytest.approx(50 / (50 + 5 + 10))
    assert a["precision"] == pytest.approx(50 / 55) and a["recall"] == pytest.approx(50 / 60)
    assert b["iou"] == pytest.approx(30 / (30 + 10 + 10))
    assert b["f1"] == pytest.approx(60 / (60 + 10 + 10))
    # c is predicted (5 pixels of b) but never true: IoU and precision 0, no recall
    assert cc["iou"] == 0.0 and cc["precision"] == 0.0 and cc["recall"] is None
    assert s["classes"]["d"]["iou"] is None  # neither true nor predicted: no score
    assert s["mean_iou"] == pytest.approx((50 / 65 + 30 / 50 + 0.0) / 3)
    assert s["fw_iou"] == pytest.approx(60 / 100 * 50 / 65 + 40 / 100 * 30 / 50)
    assert s["accuracy"] == pytest.approx(80 / 100)


@pytest.mark.parametrize("d", [1, 3, 7])
def test_a_shifted_square_scores_its_closed_form(d):
    side = 20
    truth = np.zeros((40, 60), np.uint8)
    truth[10 : 10 + side, 10 : 10 + side] = 1
    pred = np.roll(truth, d, axis=1)
    s = scores(confusion(truth, pred, 2)[0], ("background", "crack"))
    assert s["classes"]["crack"]["iou"] == pytest.approx((side - d) / (side + d))
    for k in (0, 1, 2, 5, 10):
        t = Tolerant()
        t.add(truth, pred, k)
        # the shifted square's columns within k of the truth: side - d + min(k, d)
        want = (side - d + min(k, d)) / side
        got = t.scores()
        assert got["precision"] == pytest.approx(want) and got["recall"] == pytest.approx(want)


def test_confusion_by_bins_sums_to_the_whole():
    rng = np.random.default_rng(1)
    t, p = rng.integers(0, 4, (30, 40)), rng.integers(0, 4, (30, 40))
    bins = rng.integers(-1, 3, (30, 40))
    split = confusion(t, p, 4, bins, 3)
    assert split.sum(axis=0).tolist() == confusion(t[bins >= 0], p[bins >= 0], 4)[0].tolist()


# -- on a generated dataset --------------------------------------------------------------


#: close-ups of the testbed's south facade at 320x180: cracks 0.9-2.6 px wide
CLOSEUP = {
    "plan": {
        "kind": "facade_pass",
        "name": "closeup",
        "facades": ["south"],
        "standoff_m": 1.8,
        "min_standoff_m": 1.5,
        "z_min_m": 0.8,
        "z_max_m": 2.0,
        "overlap": 0.0,
        "span_m": [0.5, 4.5],
    },
    "camera": {"sensor": "nikon_d3300", "focal_mm": 55, "far": 200},
    "size": [320, 180],
}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, testbed_dataset) -> Path:
    """The bundled testbed (damaged, in its city): a UAV ring of 6 views and 2 ground
    photos at 96x64, where its cracks are far finer than a pixel (ignored), and 18
    close-ups where they are 1-3 px wide."""
    surveys = [{"plan": {"kind": "ground", "views": 2}}, CLOSEUP]
    tmp = tmp_path_factory.mktemp("evaluate")
    return testbed_dataset(tmp, 96, 64, surveys, depth_float=True)


def test_crack_width_and_ignore_labels_follow_the_instance_table_and_the_gsd(dataset):
    table = {
        e["id"]: e
        for e in json.loads((dataset / "buildings" / "b00.json").read_text())["instances"]
    }
    ignored = resolved = 0
    for entry in read_manifest(dataset).values():
        labels = read_labels(dataset, entry)
        crack = labels["crack"] > 0
        want = np.zeros(crack.shape, np.uint16)
        for iid in np.unique(labels["instance"][crack]).tolist():
            at = crack & (labels["instance"] == iid)
            want[at] = round(table[iid]["crack_width_mm"] * 1000)
        assert np.array_equal(labels["crack_width"], want)
        assert (labels["crack_width"][crack] > 0).all()
        depth = np.load(dataset / entry["files"]["depth"])  # float32 metres
        gsd_um = depth.astype(np.float64) * 1e6 / entry["camera"]["K"][0][0]
        ignore = crack & (labels["crack_width"] < 0.5 * gsd_um)
        assert np.array_equal(labels["ignore"], ignore.astype(np.uint8))
        ignored += int(ignore.sum())
        resolved += int((crack & ~ignore).sum())
    assert ignored > 0 and resolved > 0  # the hard case and the easy one


def _perfect(dataset: Path, folder: Path, sets: tuple[str, ...]) -> None:
    for frame, entry in read_manifest(dataset).items():
        labels = read_labels(dataset, entry)
        for s in sets:
            (folder / s).mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(folder / s / f"{frame}.png"), labels[s])


def test_perfect_predictions_score_one_everywhere(dataset, tmp_path, capsys):
    pred = tmp_path / "perfect"
    _perfect(dataset, pred, ("component", "damage_state", "crack", "spall"))
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text(encoding="utf-8"))
    frames = read_manifest(dataset)
    ignore = sum(int(read_labels(dataset, e)["ignore"].sum()) for e in frames.values())
    for s in ("component", "damage_state", "crack", "spall"):
        r = m["sets"][s]
        assert r["frames"] == len(frames) and r["missing"] == 0
        assert set(r["by"]["kind"]) == {"uav_survey", "ground", "facade_pass"}
        assert r["ignored_pixels"] == (ignore if s == "crack" else 0)
        assert r["all"]["mean_iou"] == 1.0 and r["all"]["accuracy"] == 1.0
        for kind, group in r["by"].items():
            for value, sc in group.items():
                assert sc["mean_iou"] == 1.0, (s, kind, value)
        assert set(r["by"]) >= {"split", "building", "kind", "damage_state", "gsd"}
    assert set(m["sets"]["crack"]["by"]["crack_width"]) == {"0.5-1 px", "1-2 px", "2-4 px"}
    assert m["sets"]["crack"]["tolerant"]["all"]["f1"] == 1.0
    assert f"damage_state: {len(frames)} frames, mean IoU 1.000" in capsys.readouterr().err
    for name in ("report.md", "report.html", "confusion/component.csv", "confusion/crack.png"):
        assert (tmp_path / "ev" / name).is_file(), name
    assert cv2.imread(str(tmp_path / "ev" / "confusion" / "component.png")) is not None


def test_a_known_confusion_is_counted_and_missing_frames_are_reported(dataset, tmp_path):
    pred = tmp_path / "ds1"
    truth_counts = np.zeros((5, 5), np.int64)
    frames = list(read_manifest(dataset).items())
    for frame, entry in frames[:6]:  # the UAV ring only: the others have no prediction
        t = read_labels(dataset, entry)["damage_state"]
        p = t.copy()
        p[t == 4] = 3  # every DS3 pixel predicted DS2
        (pred / "damage_state").mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(pred / "damage_state" / f"{frame}.png"), p)
        for i in range(5):
            truth_counts[i, i if i != 4 else 3] += int((t == i).sum())
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text(encoding="utf-8"))
    r = m["sets"]["damage_state"]
    assert r["confusion"] == truth_counts.tolist()
    cv2.imwrite(str(pred / "damage_state" / "b09_uav_survey_0000.png"), p)  # no such frame
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    r = json.loads((tmp_path / "ev" / "metrics.json").read_text())["sets"]["damage_state"]
    assert r["unmatched_predictions"] == 1
    assert r["frames"] == 6 and r["missing"] == len(frames) - 6
    assert r["missing_frames"] == [f for f, _ in frames[6:26]]  # the first 20
    assert set(r["by"]["kind"]) == {"uav_survey"}
    assert r["all"]["classes"]["ds3"]["recall"] == 0.0
    csv = (tmp_path / "ev" / "confusion" / "damage_state.csv").read_text().splitlines()
    assert csv[0] == "truth \\ prediction," + ",".join(class_names("damage_state"))
    assert [int(x) for x in csv[4].split(",")[1:]] == truth_counts[3].tolist()
    # per damage state under the pixel: DS3's pixels are all wrong, DS1's all right
    by = r["by"]["damage_state"]
    assert by["DS3"]["accuracy"] == 0.0 and by["DS3"]["pixels"] == truth_counts[4].sum() > 0
    assert by["DS1"]["accuracy"] == 1.0
    report = (tmp_path / "ev" / "report.md").read_text()
    assert f"6 frames scored, {len(frames) - 6} without a prediction" in report


def test_crack_recall_by_width_in_pixels(dataset, tmp_path):
    """A detector that misses every crack under 1 px wide: recall 0 in the 0.5-1 px bin
    and 1 above; the ignored (finer than half a pixel) pixels count nowhere."""
    pred = tmp_path / "wide"
    (pred / "crack").mkdir(parents=True)
    for frame, entry in read_manifest(dataset).items():
        labels = read_labels(dataset, entry)
        depth = np.load(dataset / entry["files"]["depth"]).astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            px = labels["crack_width"] / (depth * 1e6 / entry["camera"]["K"][0][0])
        found = (labels["crack"] > 0) & (px >= 1.0)
        cv2.imwrite(str(pred / "crack" / f"{frame}.png"), found.astype(np.uint8))
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text(encoding="utf-8"))
    by = m["sets"]["crack"]["by"]["crack_width"]
    assert by["0.5-1 px"]["classes"]["crack"]["recall"] == 0.0
    assert by["1-2 px"]["classes"]["crack"]["recall"] == 1.0
    assert by["2-4 px"]["classes"]["crack"]["recall"] == 1.0
    # precision is 1: no predicted pixel falls outside a true crack
    assert m["sets"]["crack"]["all"]["classes"]["crack"]["precision"] == 1.0


def test_masks_may_be_0_255(dataset, tmp_path):
    pred = tmp_path / "p255"
    _perfect(dataset, pred, ("crack",))
    for f in (pred / "crack").glob("*.png"):
        cv2.imwrite(str(f), cv2.imread(str(f), cv2.IMREAD_UNCHANGED) * 255)
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text(encoding="utf-8"))
    assert m["sets"]["crack"]["all"]["mean_iou"] == 1.0


def test_bad_predictions_exit_2_naming_the_file_and_value(dataset, tmp_path, capsys):
    frames = list(read_manifest(dataset))
    pred = tmp_path / "bad"
    _perfect(dataset, pred, ("component",))
    small = pred / "component" / f"{frames[2]}.png"
    cv2.imwrite(str(small), np.zeros((10, 12), np.uint8))
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 2
    err = capsys.readouterr().err
    assert f"{frames[2]}.png: 12x10, but frame {frames[2]} is 96x64" in err
    assert "Traceback" not in err and not (tmp_path / "ev").exists()

    _perfect(dataset, pred, ("component",))
    img = cv2.imread(str(small), cv2.IMREAD_UNCHANGED)
    img[3, 5] = 9  # the component set has ids 0..6
    cv2.imwrite(str(small), img)
    assert main(["evaluate", str(dataset), str(pred)]) == 2
    err = capsys.readouterr().err
    assert f"{frames[2]}.png: value 9 at pixel (5, 3); this label set has 0..6" in err

    other = tmp_path / "other"
    (other / "damage").mkdir(parents=True)
    cv2.imwrite(str(other / "damage" / "b07_ground_0001.png"), np.zeros((64, 96), np.uint8))
    assert main(["evaluate", str(dataset), str(other)]) == 2
    err = capsys.readouterr().err
    assert "b07_ground_0001.png: no frame 'b07_ground_0001'" in err

    assert main(["evaluate", str(dataset), str(tmp_path / "none")]) == 2
    assert "no such folder of predictions" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["evaluate", str(dataset), str(empty)]) == 2
    assert "no predictions: expected PNGs in one of its folders" in capsys.readouterr().err
    assert main(["evaluate", str(dataset), str(pred), "--sets", "walls"]) == 2
    assert "--sets: 'walls' is not a label set" in capsys.readouterr().err
    shutil.rmtree(pred)

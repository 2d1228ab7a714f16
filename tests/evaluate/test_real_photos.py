"""``rastergen evaluate --masks``: predictions scored against masks from outside
rastergen (a public crack dataset's layout), with the fixed protocol: bootstrap
confidence intervals of fixed seed and the false-alarm rate on undamaged surfaces."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.cli import main
from rastergen.evaluate.metrics import bootstrap_ci


def _photos(tmp: Path) -> tuple[Path, list[np.ndarray]]:
    """Six 'real' crack masks as a crack dataset ships them (JPEG, 0/255, so with
    compression noise), the last two of undamaged surfaces (all black)."""
    truth = tmp / "CRACK500" / "masks"
    truth.mkdir(parents=True)
    masks = []
    rng = np.random.default_rng(2)
    for i in range(6):
        m = np.zeros((90, 120), np.uint8)
        if i < 4:
            pts = rng.integers(5, 85, (4, 2)) * [1, 1]
            cv2.polylines(m, [pts.astype(np.int32)], False, 255, 3)
        cv2.imwrite(str(truth / f"img_{i:03d}.jpg"), m, [cv2.IMWRITE_JPEG_QUALITY, 75])
        masks.append((m > 127).astype(np.uint8))
    return truth, masks


def test_perfect_predictions_of_real_masks_score_1_with_a_collapsed_interval(tmp_path):
    truth, _ = _photos(tmp_path)
    pred = tmp_path / "model" / "crack"
    pred.mkdir(parents=True)
    for i in range(6):  # the masks as the JPEGs decode: what the evaluator reads
        grey = cv2.imread(str(truth / f"img_{i:03d}.jpg"), cv2.IMREAD_GRAYSCALE)
        cv2.imwrite(str(pred / f"img_{i:03d}.png"), (grey > 127).astype(np.uint8) * 255)
    out = tmp_path / "eval"
    assert (
        main(
            ["evaluate", str(truth), str(tmp_path / "model"), "--masks", "crack", "--out", str(out)]
        )
        == 0
    )
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    r = m["sets"]["crack"]
    assert r["frames"] == 6 and r["missing"] == 0
    assert r["all"]["classes"]["crack"]["iou"] == 1.0
    assert r["ci95"]["iou"]["crack"] == [1.0, 1.0] and r["ci95"]["seed"] == 0
    assert r["false_alarms"] == {
        "clean_frames": 2,
        "frames_with_an_alarm": 0,
        "frame_rate": 0.0,
        "pixel_rate": 0.0,
    }
    assert (
        "confidence intervals: bootstrap over frames, 1000 resamples, seed 0"
        in (out / "report.md").read_text()
    )


def test_false_alarms_on_undamaged_surfaces_and_a_missing_photo(tmp_path):
    truth, masks = _photos(tmp_path)
    pred = tmp_path / "model"
    pred.mkdir()
    for i in range(5):  # img_005 has no prediction
        p = masks[i].copy()
        if i == 4:  # an undamaged surface: a false alarm of 10 pixels
            p[40, 50:60] = 1
        cv2.imwrite(str(pred / f"img_{i:03d}.png"), p)
    out = tmp_path / "eval"
    assert main(["evaluate", str(truth), str(pred), "--masks", "crack", "--out", str(out)]) == 0
    r = json.loads((out / "metrics.json").read_text(encoding="utf-8"))["sets"]["crack"]
    assert r["missing"] == 1 and r["missing_frames"] == ["img_005"]
    fa = r["false_alarms"]
    assert fa["clean_frames"] == 1 and fa["frames_with_an_alarm"] == 1
    assert fa["frame_rate"] == 1.0 and fa["pixel_rate"] == pytest.approx(10 / (90 * 120))


def test_the_bootstrap_is_fixed_and_brackets_the_estimate():
    rng = np.random.default_rng(4)
    frames = []
    for _ in range(40):
        tp, fp, fn = rng.integers(50, 150, 3)
        frames.append(np.array([[5000, fp], [fn, tp]]))
    stack = np.stack(frames)
    a = bootstrap_ci(stack, ("background", "crack"))
    assert a == bootstrap_ci(stack, ("background", "crack"))  # the same protocol, the same
    total = stack.sum(axis=0)
    iou = total[1, 1] / (total[1, 1] + total[0, 1] + total[1, 0])
    lo, hi = a["iou"]["crack"]
    assert lo < iou < hi and hi - lo < 0.2


def test_bad_real_mask_input_exits_2(tmp_path, capsys):
    truth, _ = _photos(tmp_path)
    other = tmp_path / "other"
    other.mkdir()
    cv2.imwrite(str(other / "photo_1.png"), np.zeros((90, 120), np.uint8))
    assert main(["evaluate", str(truth), str(other), "--masks", "crack"]) == 2
    assert "photo_1.png: no prediction in" in capsys.readouterr().err
    cv2.imwrite(str(other / "img_000.png"), np.zeros((10, 10), np.uint8))
    assert main(["evaluate", str(truth), str(other), "--masks", "crack"]) == 2
    assert "img_000.png: 10x10, but frame img_000 is 120x90" in capsys.readouterr().err
    assert main(["evaluate", str(tmp_path / "nowhere"), str(other), "--masks", "crack"]) == 2
    assert "no such folder of masks" in capsys.readouterr().err
    assert main(["evaluate", str(truth), str(other), "--masks", "wall"]) == 2
    assert "--masks: 'wall'; allowed: crack, spall, rebar" in capsys.readouterr().err

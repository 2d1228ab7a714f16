"""The reference predictor: its crack detectors against drawn lines of known place, and
the whole loop (baseline -> evaluate) on a generated dataset."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.cli import main
from rastergen.dataset.folder import read_labels, read_manifest
from rastergen.evaluate.baseline import detect_cracks, frangi_dark
from rastergen.evaluate.metrics import Tolerant
from rastergen.labels import DAMAGE_STATE


def _wall_with_a_crack() -> tuple[np.ndarray, np.ndarray]:
    """A textured light wall (noise) with a dark crack 2 px wide, drawn as a polyline;
    the crack's own mask."""
    rng = np.random.default_rng(3)
    grey = np.clip(170 + rng.normal(0, 6, (120, 160)), 0, 255).astype(np.uint8)
    truth = np.zeros((120, 160), np.uint8)
    pts = np.array([[20, 30], [60, 50], [95, 45], [140, 90]], np.int32)
    cv2.polylines(truth, [pts], False, 1, 2)
    grey[truth > 0] = 70
    return np.dstack([grey] * 3), truth


@pytest.mark.parametrize("detector", ["frangi", "blackhat"])
def test_the_detectors_find_a_drawn_crack_and_little_else(detector):
    rgb, truth = _wall_with_a_crack()
    found = detect_cracks(rgb, detector)
    t = Tolerant()
    t.add(truth, found, 2)
    s = t.scores()
    assert s["recall"] > 0.9 and s["precision"] > 0.9, s
    blank = np.dstack([np.full((120, 160), 170, np.uint8)] * 3)
    assert not detect_cracks(blank, detector).any()


def test_frangi_responds_across_a_dark_line_not_a_bright_one():
    img = np.full((41, 41), 0.7)
    img[:, 20] = 0.2  # dark
    v = frangi_dark(img)
    assert v[20, 20] == v.max() > 0 and v[20, 5] < 0.01 * v.max()
    bright = frangi_dark(1.0 - img)  # a bright line is no crack: nothing on it, and
    assert not bright[:, 19:22].any()  # its flanks (Frangi's side lobes) stay weak
    assert bright.max() < v.max() / 3


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, testbed_dataset) -> Path:
    return testbed_dataset(tmp_path_factory.mktemp("baseline"), 160, 120)


def test_the_baseline_runs_the_loop_end_to_end(dataset, tmp_path, capsys):
    pred = tmp_path / "pred"
    assert main(["baseline", str(dataset), "--out", str(pred)]) == 0
    info = json.loads((pred / "baseline.json").read_text(encoding="utf-8"))
    frames = read_manifest(dataset)
    counts: Counter[str] = Counter()
    for e in frames.values():  # every frame of the testbed is in its train split
        counts.update(
            {k: v for k, v in e["pixels"]["damage_state"].items() if k != "not_a_component"}
        )
    majority = max(counts, key=lambda k: counts[k])
    assert info["damage_state"]["majority"] == majority
    for frame, entry in frames.items():
        labels = read_labels(dataset, entry)
        component = labels["component"]
        ds = cv2.imread(str(pred / "damage_state" / f"{frame}.png"), cv2.IMREAD_UNCHANGED)
        want = np.where(labels["damage_state"] > 0, DAMAGE_STATE.by_name(majority).id, 0)
        assert np.array_equal(ds, want)  # exactly the components that carry a state
        crack = cv2.imread(str(pred / "crack" / f"{frame}.png"), cv2.IMREAD_UNCHANGED)
        assert crack.shape == component.shape and set(np.unique(crack)) <= {0, 1}
    assert main(["evaluate", str(dataset), str(pred), "--out", str(tmp_path / "ev")]) == 0
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text(encoding="utf-8"))
    ds = m["sets"]["damage_state"]["all"]
    # the majority class is all of its pixels' recall, none of the others'; and the
    # pixels of no state are all found (the components are given)
    assert ds["classes"][majority]["recall"] == 1.0
    assert ds["classes"]["not_a_component"]["recall"] == 1.0
    assert all(
        c["recall"] in (0.0, None)
        for n, c in ds["classes"].items()
        if n not in (majority, "not_a_component")
    )
    assert m["sets"]["crack"]["frames"] == len(frames)
    assert main(["baseline", str(dataset), "--out", str(pred), "--detector", "canny"]) == 2
    assert "--detector: 'canny'; allowed: frangi, blackhat" in capsys.readouterr().err

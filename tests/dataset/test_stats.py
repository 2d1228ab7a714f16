"""A dataset's ``stats.json`` and ``report.md`` against the files themselves: label
pixels counted from the label PNGs, components from the damage tables."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.cli import main
from rastergen.dataset.schema import MANIFEST_SCHEMA
from rastergen.labels import LABEL_SETS

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, testbed_dataset) -> Path:
    """The bundled testbed (damaged, in its city) at 96x64, one UAV ring of 6 views."""
    return testbed_dataset(tmp_path_factory.mktemp("stats"), 96, 64)


def test_stats_count_the_pixels_of_the_label_files_and_the_damage_tables(dataset):
    import jsonschema

    stats = json.loads((dataset / "stats.json").read_text(encoding="utf-8"))
    entries = [json.loads(x) for x in (dataset / "manifest.jsonl").read_text().splitlines()]
    assert stats["frames"]["total"] == len(entries) == 6
    for name in ("component", "damage_state", "damage"):
        want: Counter[str] = Counter()
        for e in entries:
            jsonschema.validate(e, MANIFEST_SCHEMA)
            image = cv2.imread(str(dataset / e["files"][name]), cv2.IMREAD_UNCHANGED)
            counts = np.bincount(image.ravel(), minlength=len(LABEL_SETS[name].labels))
            frame = {lab.name: int(counts[lab.id]) for lab in LABEL_SETS[name].labels}
            assert e["pixels"][name] == {k: v for k, v in frame.items() if v}
            want.update(frame)
        assert stats["pixels"]["all"][name] == {k: v for k, v in want.items() if v}
        assert sum(want.values()) == 6 * 96 * 64
    rows = json.loads((dataset / "buildings" / "b00.json").read_text())["damage"]
    states = Counter(r["damage_state"] for r in rows)
    total = stats["components"]["total"]
    assert [total[f"DS{s}"] for s in range(4)] == [states[s] for s in range(4)]
    assert sum(total.values()) == len(rows) > 0
    assert stats["components"]["share"]["DS1"] == pytest.approx(states[1] / len(rows), abs=1e-4)
    report = (dataset / "report.md").read_text(encoding="utf-8")
    assert (
        f"| **all** | {total['DS0']} | {total['DS1']} | {total['DS2']} | {total['DS3']} |" in report
    )
    assert "| frames | 6 | 4688 |" in report  # beside the paper's QuakeCity


def test_generate_prints_the_damage_mix(dataset, capsys, tmp_path):
    cfg = dataset.parent / "testbed.yaml"
    assert main(["generate", str(cfg), "--out", str(tmp_path / "again")]) == 0
    err = capsys.readouterr().err
    stats = json.loads((dataset / "stats.json").read_text(encoding="utf-8"))
    n = stats["components"]["total"]["DS2"]
    assert f"DS2 {n} (" in err and "report.md" in err

"""Benchmark ``rastergen evaluate`` and ``rastergen baseline`` on a generated dataset.

Makes perfect predictions of a dataset (its own labels) for ``--sets``, then times, in
alternating rounds: reading every frame's truth and prediction PNGs alone (the
reference: what any evaluator must do), ``evaluate`` of those predictions (scores,
breakdowns, tolerant scores, intervals, reports), and the baseline predictor. Prints
the medians in ms per frame and as multiples of the reference.

    python tools/bench_evaluate.py out/quickstart [--rounds 3] [--sets damage_state,crack]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import cv2

from rastergen.dataset.folder import read_labels, read_manifest
from rastergen.evaluate.baseline import run_baseline
from rastergen.evaluate.report import write_report
from rastergen.evaluate.run import evaluate, metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--sets", default="component,damage_state,damage,crack")
    args = parser.parse_args()
    sets = args.sets.split(",")
    frames = read_manifest(args.dataset)
    tmp = Path(tempfile.mkdtemp(prefix="bench_evaluate_"))
    try:
        pred = tmp / "perfect"
        for frame, entry in frames.items():
            labels = read_labels(args.dataset, entry)
            for s in sets:
                (pred / s).mkdir(parents=True, exist_ok=True)
                cv2.imwrite(str(pred / s / f"{frame}.png"), labels[s])
        times: dict[str, list[float]] = {
            "read the PNGs (reference)": [],
            "evaluate": [],
            "baseline": [],
        }
        for r in range(args.rounds):
            t = time.perf_counter()
            for frame, entry in frames.items():
                read_labels(args.dataset, entry)
                for s in sets:
                    cv2.imread(str(pred / s / f"{frame}.png"), cv2.IMREAD_UNCHANGED)
            times["read the PNGs (reference)"].append(time.perf_counter() - t)
            t = time.perf_counter()
            m = metrics(evaluate(args.dataset, pred, sets, 2.0), 2.0)
            write_report(tmp / f"eval{r}", m, "bench")
            times["evaluate"].append(time.perf_counter() - t)
            t = time.perf_counter()
            run_baseline(args.dataset, tmp / f"baseline{r}")
            times["baseline"].append(time.perf_counter() - t)
        ref = statistics.median(times["read the PNGs (reference)"])
        n = len(frames)
        size = next(iter(frames.values()))["camera"]
        print(
            f"{args.dataset}: {n} frames (first {size['width']}x{size['height']}), sets {sets}, "
            f"{args.rounds} rounds (medians)"
        )
        print("| step | s | ms/frame | vs reference |")
        print("|---|---|---|---|")
        for name, ts in times.items():
            s = statistics.median(ts)
            print(f"| {name} | {s:.2f} | {1000 * s / n:.1f} | {s / ref:.2f}x |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

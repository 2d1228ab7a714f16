"""Project a dataset's wall time onto Ray clusters from its measured per-task costs.

A ``generate --ray`` run keeps every task it ran in its ``timing.json`` (kind,
building, frames, start, end, node; over every resumed part). This tool takes those
costs per building (its FE panel tasks, its prepare task, its seconds per frame) and
replays them onto clusters of 1, 8 and 64 nodes through the driver's own admission
(``rastergen.cluster.admission``): whenever a task ends, the ready work starts by
priority (prepares, render tasks, panels) while its CPUs fit. It prints the projected wall
time of the dataset itself and of a city of ``--buildings`` buildings (building ``b``
costs what measured building ``b mod n`` cost; its FE panels are all new, at the
measured mean seconds per panel times its own number of wall types), beside the
reference: the same model run on the measured machine's CPUs, against the wall time
that machine measured.

Assumptions (printed with the table): every node has ``--cores`` cores as fast as the
measuring machine's; a render or prepare task takes ``--render-cpus`` of them, a panel
task one; frames render as fast per core as measured (two 1-thread renderers gave the
frames/s of one 2-thread one, docs/benchmarks.md); tasks are packed onto the
cluster's CPUs as one pool; the shared caches and the network keep up; the driver
writes the files at the rate it was measured to (its load is printed: above 100 %
the driver would bound the run).

    python tools/project_cluster.py out/quakecity [--buildings 100] [--cores 16]
"""

from __future__ import annotations

import argparse
import heapq
import json
import statistics
from dataclasses import dataclass, field
from pathlib import Path

from rastergen.cluster.admission import Admission, Work

#: a panel task shorter than this found its panel in the cache (analysed by a part
#: interrupted before its building's prepare ran): it is left out of the costs
CACHE_HIT_S = 1.0


@dataclass
class Building:
    panels: list[float] = field(default_factory=list)  # seconds of each FE panel task
    prepare: float = 0.0  # seconds of its prepare task
    frames: int = 0
    frame_s: float = 0.0  # seconds per frame of its frame tasks (on render_cpus CPUs)


def measured(timing: dict) -> tuple[dict[int, Building], float, int]:
    """Per building its measured costs, the runs' wall seconds and the CPUs of the run."""
    parts = timing.get("ray")
    if not parts:
        raise SystemExit("timing.json holds no Ray tasks: generate the dataset with --ray")
    out: dict[int, Building] = {}
    frame_time: dict[int, float] = {}
    wall, cpus = 0.0, 0
    for part in parts:
        tasks = part["tasks"]
        cpus = max(cpus, part["cpus"])
        if tasks:
            wall += max(t["end"] for t in tasks) - min(t["start"] for t in tasks)
        for t in tasks:
            b = out.setdefault(t["building"], Building())
            dt = t["end"] - t["start"]
            if t["kind"] == "panel":
                if dt >= CACHE_HIT_S:  # else a panel an earlier part had analysed
                    b.panels.append(dt)
            elif t["kind"] == "prepare":
                b.prepare = max(b.prepare, dt)
            else:
                b.frames += t["frames"]
                frame_time[t["building"]] = frame_time.get(t["building"], 0.0) + dt
    for k, b in out.items():
        b.frame_s = frame_time.get(k, 0.0) / max(1, b.frames)
    return out, wall, cpus


def per_kind(timing: dict) -> dict[str, dict[str, float]]:
    """Per task kind over every part: count, seconds of the tasks and the sum of the
    stage seconds they recorded (``stages``, by stage name)."""
    out: dict[str, dict[str, float]] = {}
    for part in timing.get("ray", []):
        for t in part["tasks"]:
            row = out.setdefault(t["kind"], {"tasks": 0, "seconds": 0.0})
            row["tasks"] += 1
            row["seconds"] += t["end"] - t["start"]
            for stage, dt in t.get("stages", {}).items():
                row[stage] = row.get(stage, 0.0) + dt
    return out


def tasks_of(buildings: list[Building], chunk: int, render_cpus: int) -> list[tuple[Work, float]]:
    """The driver's work list and each work's seconds: per building its panels, then
    its prepare (on ``render_cpus`` CPUs); then every frame task, after its building's
    prepare."""
    tasks: list[tuple[Work, float]] = []
    prepare_of = []
    for k, b in enumerate(buildings):
        panel_ids = []
        for s in b.panels:
            panel_ids.append(len(tasks))
            tasks.append((Work("panel", k, 1), s))
        prepare_of.append(len(tasks))
        tasks.append((Work("prepare", k, render_cpus, tuple(panel_ids)), b.prepare))
    for k, b in enumerate(buildings):
        for a in range(0, b.frames, chunk):
            n = min(chunk, b.frames - a)
            tasks.append((Work("frames", k, render_cpus, (prepare_of[k],)), n * b.frame_s))
    return tasks


def schedule(tasks: list[tuple[Work, float]], cpus: int) -> float:
    """Makespan of ``tasks`` (work, seconds) on a pool of ``cpus`` CPUs, started as the
    driver starts them (``rastergen.cluster.admission.Admission``): whenever work ends,
    the ready work by priority while it fits."""
    queue = Admission([w for w, _ in tasks])
    running: list[tuple[float, int]] = []  # (end, work)
    now = 0.0
    while True:
        for i in queue.admit(cpus):
            if queue.work[i].cpus > cpus:
                raise SystemExit("a task needs more CPUs than the cluster has: lower --render-cpus")
            heapq.heappush(running, (now + tasks[i][1], i))
        if not running:
            return now
        now = running[0][0]
        while running and running[0][0] <= now:  # every task that ends now
            queue.done(heapq.heappop(running)[1])


def _hours(s: float) -> str:
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a dataset folder made with --ray")
    parser.add_argument("--buildings", type=int, default=100, help="size of the larger city")
    parser.add_argument("--cores", type=int, default=16, help="cores per node")
    parser.add_argument("--render-cpus", type=int, default=2, help="CPUs per render task")
    parser.add_argument("--chunk", type=int, default=16, help="frames per render task")
    parser.add_argument("--nodes", default="1,8,64", help="cluster sizes to project")
    args = parser.parse_args()
    timing = json.loads((args.dataset / "timing.json").read_text(encoding="utf-8"))
    per, wall, cpus = measured(timing)
    # a building whose prepare or frames the run has not reached yet (an interrupted
    # part) has no costs to replay: the projection uses the complete ones
    complete = sorted(k for k, b in per.items() if b.prepare and b.frames)
    if not complete:
        raise SystemExit("no building of this run has both its prepare and its frames")
    data = [per[k] for k in complete]
    manifest = (args.dataset / "manifest.jsonl").read_text(encoding="utf-8").splitlines()
    size = sum(
        (args.dataset / f).stat().st_size
        for line in manifest
        for f in json.loads(line)["files"].values()
    )
    frames = sum(b.frames for b in per.values())
    write_s = timing.get("write (driver)", 0.0)
    mb_per_frame = size / max(1, len(manifest)) / 1e6
    mean_panel = statistics.fmean([s for b in data for s in b.panels] or [0.0])
    dataset_json = json.loads((args.dataset / "dataset.json").read_text(encoding="utf-8"))
    types = _wall_types(dataset_json["config"])
    city = []
    for i in range(args.buildings):
        b = data[i % len(data)]
        city.append(Building([mean_panel] * types[i % len(types)], b.prepare, b.frames, b.frame_s))
    model = schedule(tasks_of([per[k] for k in sorted(per)], args.chunk, args.render_cpus), cpus)
    print(f"measured: {len(per)} buildings, {frames} frames made by Ray tasks on {cpus} CPUs")
    if len(complete) < len(per):
        print(f"  complete (prepare and frames): {len(complete)}, used for the projection")
    print(f"  wall {_hours(wall)} (tasks' first start to last end, all parts)")
    print(f"  the model on {cpus} CPUs: {_hours(model)} ({model / max(wall, 1e-9):.2f}x measured)")
    print(
        f"  per building: {statistics.fmean([sum(b.panels) for b in data]):.0f} s of new FE "
        f"panels (mean {mean_panel:.1f} s each), prepare "
        f"{statistics.fmean([b.prepare for b in data]):.0f} s, "
        f"{statistics.fmean([b.frame_s for b in data if b.frames]):.2f} s per frame "
        f"on {args.render_cpus} CPUs; {mb_per_frame:.2f} MB per frame"
    )
    print("  tasks over every part (seconds; stages where the tasks recorded them):")
    for kind, row in sorted(per_kind(timing).items()):
        stages = ", ".join(
            f"{name} {dt:.0f}" for name, dt in row.items() if name not in ("tasks", "seconds")
        )
        print(
            f"    {kind}: {row['tasks']:.0f} tasks, {row['seconds']:.0f} s"
            + (f" ({stages})" if stages else "")
        )
    # timing.json's stage seconds are the last part's: so are the frames they wrote
    last = sum(t["frames"] for t in timing["ray"][-1]["tasks"] if t["kind"] == "frames")
    drive_rate = last / write_s if write_s and last else float("inf")
    print(
        f"  the driver wrote {drive_rate:.0f} frames/s at most "
        f"({last} frames in {write_s:.0f} s writing, the last part)"
    )
    print()
    print(
        f"| nodes ({args.cores} cores) | its {len(data)} complete buildings | "
        f"city of {args.buildings} | driver load (city) |"
    )
    print("|---|---|---|---|")
    city_tasks = tasks_of(city, args.chunk, args.render_cpus)
    city_frames = sum(b.frames for b in city)
    for n in (int(x) for x in args.nodes.split(",")):
        a = schedule(tasks_of(data, args.chunk, args.render_cpus), n * args.cores)
        c = schedule(city_tasks, n * args.cores)
        load = f"{100 * city_frames / c / drive_rate:.0f} %" if write_s and last else "not measured"
        print(f"| {n} | {_hours(a)} | {_hours(c)} | {load} |")


def _wall_types(config: dict) -> list[int]:
    """Number of FE wall types of each building of the dataset's config."""
    from rastergen.spec.config import parse_config
    from rastergen.structure.components import wall_types

    run = parse_config(config)
    local = run.structure.local
    return [
        len(wall_types(run.dataset_building_spec(k), local)) for k in range(run.building_count())
    ]


if __name__ == "__main__":
    main()

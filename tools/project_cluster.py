"""Project a dataset's wall time onto Ray clusters from its measured per-task costs.

A ``generate --ray`` run keeps every task it ran in its ``timing.json`` (kind,
building, frames, start, end, node; over every resumed part). This tool takes those
costs per building (its FE panel tasks, its prepare task, its seconds per frame) and
schedules them, the way the driver submits them (per building its panels, then its
prepare; then every frame task after its building's prepare), onto clusters of 1, 8
and 64 nodes by event-driven list scheduling: whenever CPUs are free, the first
waiting task whose inputs are done and that fits starts. It prints the projected wall
time of the dataset itself and of a city of ``--buildings`` buildings (building ``b``
costs what measured building ``b mod n`` cost; its FE panels are all new, at the
measured mean seconds per panel times its own number of wall types), beside the
reference: the same model run on the measured machine's CPUs, against the wall time
that machine measured.

Assumptions (printed with the table): every node has ``--cores`` cores as fast as the
measuring machine's; a render task takes ``--render-cpus`` of them and renders as fast
per core as measured (two 1-thread renderers gave the frames/s of one 2-thread one,
docs/benchmarks.md); tasks are packed onto the cluster's CPUs as one pool; the shared
caches and the network keep up; the driver writes the files at the rate it was
measured to (its load is printed: above 100 % the driver would bound the run).

    python tools/project_cluster.py out/quakecity [--buildings 100] [--cores 16]
"""

from __future__ import annotations

import argparse
import heapq
import json
import statistics
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Building:
    panels: list[float] = field(default_factory=list)  # seconds of each FE panel task
    prepare: float = 0.0  # seconds of its prepare task
    frames: int = 0
    frame_s: float = 0.0  # seconds per frame of its frame tasks (on render_cpus CPUs)


@dataclass(frozen=True)
class Task:
    order: int
    cpus: int
    seconds: float
    needs: tuple[int, ...]  # orders of the tasks it waits for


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
                b.panels.append(dt)
            elif t["kind"] == "prepare":
                b.prepare = max(b.prepare, dt)
            else:
                b.frames += t["frames"]
                frame_time[t["building"]] = frame_time.get(t["building"], 0.0) + dt
    for k, b in out.items():
        b.frame_s = frame_time.get(k, 0.0) / max(1, b.frames)
    return out, wall, cpus


def tasks_of(buildings: list[Building], chunk: int, render_cpus: int) -> list[Task]:
    """The driver's submission order: per building its panels, then its prepare; then
    every frame task, after its building's prepare."""
    tasks: list[Task] = []
    prepare_of = []
    for b in buildings:
        panel_ids = []
        for s in b.panels:
            tasks.append(Task(len(tasks), 1, s, ()))
            panel_ids.append(len(tasks) - 1)
        tasks.append(Task(len(tasks), 1, b.prepare, tuple(panel_ids)))
        prepare_of.append(len(tasks) - 1)
    for i, b in enumerate(buildings):
        for a in range(0, b.frames, chunk):
            n = min(chunk, b.frames - a)
            tasks.append(Task(len(tasks), render_cpus, n * b.frame_s, (prepare_of[i],)))
    return tasks


def schedule(tasks: list[Task], cpus: int) -> float:
    """Makespan of list scheduling ``tasks`` onto a pool of ``cpus`` CPUs: whenever
    CPUs are free, the ready tasks are started in submission order, each one that fits
    (a smaller task may pass a larger one that does not)."""
    waiting_on = {t.order: len(t.needs) for t in tasks}
    after: dict[int, list[int]] = {}
    for t in tasks:
        for n in t.needs:
            after.setdefault(n, []).append(t.order)
    by_order = {t.order: t for t in tasks}
    ready = sorted(t.order for t in tasks if not t.needs)
    running: list[tuple[float, int]] = []  # (end, order)
    free, now, finished = cpus, 0.0, 0
    while finished < len(tasks):
        keep = []
        for o in ready:
            t = by_order[o]
            if free > 0 and t.cpus <= free:
                heapq.heappush(running, (now + t.seconds, o))
                free -= t.cpus
            else:
                keep.append(o)
        ready = keep
        if not running:
            raise SystemExit("a task needs more CPUs than the cluster has: lower --render-cpus")
        now = running[0][0]
        woken = []
        while running and running[0][0] <= now:  # every task that ends now
            _, o = heapq.heappop(running)
            free += by_order[o].cpus
            finished += 1
            for nxt in after.get(o, []):
                waiting_on[nxt] -= 1
                if waiting_on[nxt] == 0:
                    woken.append(nxt)
        if woken:
            ready = sorted(ready + woken)
    return now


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
    drive_rate = len(manifest) / write_s if write_s else float("inf")
    print(f"  the driver wrote {drive_rate:.0f} frames/s at most ({write_s:.0f} s writing)")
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
        load = city_frames / c / drive_rate if drive_rate else 0.0
        print(f"| {n} | {_hours(a)} | {_hours(c)} | {100 * load:.0f} % |")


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

"""Benchmark: global nonlinear analysis per building against the paper's Table 10.

For each preset: wall time of ``global_response`` (both directions, two worker
processes on the two cores) under the default ground motion (Manjil-Abbar, 0.2 g,
53.5 s of record), with the step count, beside the paper's 15 min per building for
its global FE analysis (OpenSeesPy, same software). Also the elastic modal analysis
alone. Not a test.

    python tools/bench_structure.py [--presets corner-1 narrow-2 commercial-2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rastergen.spec import load_config
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls, wall_types
from rastergen.structure.frame2d import analyse_elastic, frame_model
from rastergen.structure.ground_motion import fema_p695_record
from rastergen.structure.response import global_response

ROOT = Path(__file__).resolve().parent.parent
PAPER_GLOBAL_S = 15 * 60
PAPER_LOCAL_STORY_S = 360 * 60  # Table 10: component-level FE, single story


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="*", default=["corner-1", "narrow-2", "commercial-2"])
    parser.add_argument("--local", default="corner-1", help="preset for the wall analyses")
    parser.add_argument("--mesh", type=float, default=LocalOptions().mesh_m)
    args = parser.parse_args()
    motion = fema_p695_record().scaled_to_pga(0.2)
    head = (
        f"{'preset':<14}{'stories':>8}{'bays':>7}{'steps':>7}{'modal s':>9}"
        f"{'global s':>10}{'paper s':>9}{'speed-up':>10}{'T1 x, y (s)':>16}"
    )
    print(head)
    print("-" * len(head))
    for name in args.presets:
        spec = load_config(ROOT / "configs" / "buildings" / f"{name}.yaml").building_spec()
        t = time.perf_counter()
        analyse_elastic(frame_model(spec, "x"), 3)
        t_modal = time.perf_counter() - t
        t = time.perf_counter()
        resp = global_response(spec, motion)
        t_global = time.perf_counter() - t
        print(
            f"{name:<14}{spec.stories:>8}{f'{spec.bays_x}x{spec.bays_y}':>7}"
            f"{len(motion.accel_g):>7}{t_modal:>9.1f}{t_global:>10.1f}{PAPER_GLOBAL_S:>9}"
            f"{PAPER_GLOBAL_S / t_global:>9.0f}x"
            f"{f'{resp.x.periods[0]:.2f}, {resp.y.periods[0]:.2f}':>16}"
        )
    print(
        "\nglobal = nonlinear time history in x and y (in parallel), Manjil-Abbar at 0.2 g; "
        "paper = Table 10, global FE analysis per building"
    )
    local_table(args.local, args.mesh)


def local_table(name: str, mesh: float) -> None:
    spec = load_config(ROOT / "configs" / "buildings" / f"{name}.yaml").building_spec()
    with tempfile.TemporaryDirectory() as cache:
        opts = LocalOptions(mesh_m=mesh, cache_dir=cache)
        n_types = len(wall_types(spec, opts))
        t = time.perf_counter()
        cold = analyse_walls(spec, opts)
        t_cold = time.perf_counter() - t
        t = time.perf_counter()
        warm = analyse_walls(spec, opts)
        t_warm = time.perf_counter() - t
    per_type = sorted(w.fields.seconds for w in cold)
    elements = sorted(w.fields.elements for w in cold)
    walls = sum(len(w.walls) for w in cold)
    print(
        f"\nwall panels of {name}, mesh {mesh} m ({elements[0]}-{elements[-1]} quads), four "
        "drift levels each, two at a time:"
    )
    print(
        f"  {walls} walls in {n_types} types; per type median {per_type[len(per_type) // 2]:.1f}"
        f" s, max {per_type[-1]:.1f} s (target <= 120 s)"
    )
    print(
        f"  whole building cold {t_cold:.0f} s (target <= 900 s), cached {t_warm:.1f} s "
        f"(target <= 30 s, {sum(w.cached for w in warm)}/{n_types} hits); paper: "
        f"{PAPER_LOCAL_STORY_S} s per story"
    )
    failed = [w for w in cold if not w.fields.converged]
    print(
        f"  not converged: {len(failed)}"
        + "".join(f"\n    {w.walls[0]}: {w.fields.message}" for w in failed)
    )


if __name__ == "__main__":
    main()

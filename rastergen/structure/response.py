"""The global structural response of a building: both directions, as plain data.

``global_response`` runs the nonlinear time history along x and along y (in two
worker processes at once, one per core, each with a time limit) under the configured
ground motion and returns periods, mode shapes and interstory drift ratios per story,
with their histories; ``write_response`` writes them as JSON, NPZ and plots. Progress
(directions done) goes through ``rastergen.progress``.
"""

from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rastergen import progress as progress_
from rastergen.spec.building import BuildingSpec
from rastergen.structure.frame2d import analyse_elastic
from rastergen.structure.ground_motion import GroundMotion, response_spectrum
from rastergen.structure.nonlinear import TimeHistory, nonlinear_model, run_time_history

if TYPE_CHECKING:  # matplotlib is imported only when plotting
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class DirectionResponse:
    direction: str
    periods: np.ndarray  # (3,) s: nonlinear model with infill, under gravity
    bare_periods: np.ndarray  # (3,) s: elastic bare frame
    mode_shapes: np.ndarray  # (modes, stories), elastic bare frame
    history: TimeHistory


@dataclass(frozen=True)
class GlobalResponse:
    building: str
    motion: GroundMotion
    x: DirectionResponse
    y: DirectionResponse

    def peak_drift(self) -> dict[str, list[float]]:
        return {d.direction: d.history.peak_drift.tolist() for d in (self.x, self.y)}

    def to_json(self) -> dict[str, Any]:
        directions = {
            d.direction: {
                "periods_s": d.periods.tolist(),
                "bare_frame_periods_s": d.bare_periods.tolist(),
                "bare_frame_mode_shapes": d.mode_shapes.tolist(),
                "peak_interstory_drift_ratio": d.history.peak_drift.tolist(),
                "converged": d.history.converged,
                "message": d.history.message,
            }
            for d in (self.x, self.y)
        }
        return {
            "building": self.building,
            "ground_motion": {
                "name": self.motion.name,
                "source": self.motion.source,
                "dt_s": self.motion.dt,
                "pga_g": self.motion.pga,
                "duration_s": self.motion.duration,
            },
            "directions": directions,
        }


def global_response(
    spec: BuildingSpec,
    motion: GroundMotion,
    timeout_s: float | None = 1800.0,
    progress: bool | None = None,
) -> GlobalResponse:
    """Both directions of ``spec`` under ``motion``; ``progress``: see
    ``rastergen.progress``."""
    models = {d: nonlinear_model(spec, d) for d in ("x", "y")}
    with (
        progress_.task(f"{spec.name}: global analysis", 2, "direction", enabled=progress) as bar,
        # each direction's time history and its bare frame's modes in processes of their
        # own, all at once: most of a small building's analysis is process start-up
        ThreadPoolExecutor(max_workers=4) as pool,
    ):
        futures = {
            pool.submit(run_time_history, m, motion, None, timeout_s): d for d, m in models.items()
        }
        modes = {d: pool.submit(analyse_elastic, m.frame, 3) for d, m in models.items()}
        histories: dict[str, TimeHistory] = {}
        for f in as_completed(futures):
            histories[futures[f]] = f.result()
            bar.update(done=",".join(sorted(histories)))
    out = {}
    for d in models:
        elastic = modes[d].result()
        out[d] = DirectionResponse(
            d, histories[d].periods, elastic.periods, elastic.shapes, histories[d]
        )
    return GlobalResponse(spec.name, motion, out["x"], out["y"])


def write_response(resp: GlobalResponse, folder: Path) -> list[Path]:
    """``response.json``, ``response.npz`` (histories) and the plots, into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "response.json", folder / "response.npz"]
    written[0].write_text(json.dumps(resp.to_json(), indent=2) + "\n")
    np.savez_compressed(
        written[1],
        ground_accel_g=resp.motion.accel_g,
        dt=resp.motion.dt,
        **{f"time_{d.direction}": d.history.time for d in (resp.x, resp.y)},
        **{f"drift_{d.direction}": d.history.drift for d in (resp.x, resp.y)},
        allow_pickle=False,  # plain arrays only; named, so the type checker keeps ** off it
    )
    written += _plots(resp, folder)
    return written


def _plots(resp: GlobalResponse, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    gm = resp.motion
    periods = np.geomspace(0.02, 4.0, 80)
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.5))
    ax[0].plot(gm.time, gm.accel_g, lw=0.6)
    ax[0].set(xlabel="time (s)", ylabel="ground acceleration (g)", title=gm.name)
    ax[1].loglog(periods, response_spectrum(gm, periods))
    for d, style in ((resp.x, "--"), (resp.y, ":")):
        ax[1].axvline(d.periods[0], ls=style, c="k", label=f"T1 {d.direction} {d.periods[0]:.2f} s")
    ax[1].set(xlabel="period (s)", ylabel="PSA (g), 5 % damping", title="response spectrum")
    ax[1].legend()
    paths.append(_save(fig, folder / "ground_motion.png"))
    fig, ax = plt.subplots(1, 2, figsize=(9, 4))
    for d in (resp.x, resp.y):
        stories = np.arange(1, len(d.history.peak_drift) + 1)
        ax[0].plot(d.history.peak_drift * 100, stories, "o-", label=d.direction)
        for k, shape in enumerate(d.mode_shapes):
            ax[1].plot(
                np.r_[0, shape * np.sign(shape[-1])],
                np.r_[0, stories],
                label=f"{d.direction} mode {k + 1} ({d.bare_periods[k]:.2f} s)",
            )
    for q in (0.125, 0.25, 0.82):
        ax[0].axvline(q, c="0.7", lw=0.8)
    ax[0].set(xlabel="peak interstory drift (%)", ylabel="story", title="drift profile")
    ax[0].legend()
    ax[1].set(xlabel="normalised displacement", ylabel="level", title="bare-frame modes")
    ax[1].legend(fontsize=7)
    paths.append(_save(fig, folder / "drift_and_modes.png"))
    return paths


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path

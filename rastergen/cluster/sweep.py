"""``rastergen sweep --ray``: a sweep's plans scored by Ray tasks.

The driver is ``rastergen.sweep.engine.run_sweep`` itself: it opens the building
(prepared scene and surface samples, into the shared scene cache), writes every
result and the tables; only the scoring moves. Plans go out in tasks of a few
plans; each Ray worker keeps one ``SweepSession`` (renderer, surface, scorer) for
the run, as each process of ``--workers`` does. Results are keyed by plan number,
so the tables are the same bytes as a run without Ray, and a worker killed
mid-task is retried by Ray (its plans are scored again, the same).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rastergen.cluster.session import (
    RayOptions,
    check_shared,
    ray_errors,
    ray_session,
    render_cpus,
)
from rastergen.errors import ConfigError
from rastergen.spec import RunConfig
from rastergen.store.cache import SceneCache
from rastergen.sweep import engine
from rastergen.sweep.engine import SweepResult, run_sweep

#: Ray's retries of a task whose worker died
MAX_RETRIES = 3

_opened: dict[str, str] = {}  # per worker process: the run whose session is open


def plans_task(
    token: str, args: tuple[Any, ...], render_cpus: int, jobs: list[tuple[int, str, dict[str, Any]]]
) -> list[dict[str, Any]]:
    """Score ``jobs`` with this worker's session of run ``token`` (opened on first use)."""
    if _opened.get("token") != token:
        os.environ["LP_NUM_THREADS"] = str(render_cpus)  # the CPUs Ray gave the task
        engine.init_worker(*args)
        _opened["token"] = token
    return [engine.score_job(job) for job in jobs]


def _batches(jobs: list[Any], cpus: int, render_cpus: int) -> list[list[Any]]:
    """Jobs in tasks small enough that every worker gets several (a lost worker costs
    one task) and large enough that a task outweighs its scheduling."""
    workers = max(1, cpus // render_cpus)
    size = max(1, min(8, len(jobs) // (4 * workers)))
    return [jobs[a : a + size] for a in range(0, len(jobs), size)]


def sweep_on_ray(
    config: RunConfig,
    config_path: Path,
    out: Path,
    options: RayOptions,
    resume: bool = False,
    force: bool = False,
    workers: int | None = None,
    cache: SceneCache | None = None,
    progress: bool = True,
    report: bool = True,
) -> SweepResult:
    """``run_sweep`` with its plans scored on Ray (module docstring); the same files."""
    if config.sweep is None:
        raise ConfigError(["sweep: missing; a config for 'sweep' needs a sweep section"])
    cache = cache or SceneCache()
    with ray_session(options) as ray:
        check_shared(ray, {"scene cache": cache.root.resolve()})
        token = os.urandom(8).hex()
        cpus_per_task = render_cpus(ray, options)
        task = ray.remote(max_retries=MAX_RETRIES, retry_exceptions=False)(plans_task)
        task = task.options(num_cpus=cpus_per_task)

        def executor(
            args: tuple[Any, ...], jobs: list[tuple[int, str, dict[str, Any]]]
        ) -> Iterator[dict[str, Any]]:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            args_ref = ray.put(args)
            pending = [
                task.remote(token, args_ref, cpus_per_task, batch)
                for batch in _batches(jobs, cpus, cpus_per_task)
            ]
            with ray_errors(ray):
                while pending:
                    ready, pending = ray.wait(pending, num_returns=1)
                    yield from ray.get(ready[0])

        return run_sweep(
            config,
            config_path,
            out,
            resume,
            force,
            workers=workers,
            cache=cache,
            progress=progress,
            report=report,
            executor=executor,
        )

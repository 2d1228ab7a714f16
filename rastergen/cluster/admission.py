"""Driver-side admission: which of a ``generate --ray`` run's tasks go to Ray next.

Handing Ray every task at once, with the dependencies as object refs, starves the
large tasks. Ray dispatches ready tasks per resource shape, and a 1-CPU FE panel
task takes each CPU as it frees, so a 2-CPU prepare or render task waits until
nearly every panel of every building has run. On 2 CPUs, the QuakeCity run's
first frames came after all the panels, not after the first building's.

So the driver keeps the queue and Ray sees only what should run now:

- work is handed out once its inputs are done (a prepare after its building's
  panels, a render task after its building's prepare);
- ready work goes by kind (prepares, then render tasks, then panels) and, within a
  kind, in the driver's order (building, then frame);
- it goes while its CPUs fit beside what already runs on the cluster's CPUs; at
  the first that does not fit nothing after it goes, so the CPUs that free are kept
  for it rather than taken by a panel behind it.

The order of the files the driver writes does not depend on any of this: only when
they come. ``tools/project_cluster.py`` replays measured tasks through this same
class, so its projections follow the driver's policy.

The budget is the cluster's CPUs as one pool, read again at every step (nodes that
join are used). A task that fits the pool but no single node waits in Ray for one,
holding its share of the budget. An autoscaler sees no demand beyond the CPUs the
cluster has: give it its nodes up front (docs/cluster.md).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

#: ready work goes in this order of kinds: the long prepares first (each one frees a
#: building's render tasks), then frames, then the short panels
PRIORITY = {"prepare": 0, "frames": 1, "panel": 2}


@dataclass(frozen=True)
class Work:
    """One task to run: its kind (a key of ``PRIORITY``), building, CPUs and the
    indices (into the run's work list) of the work it waits for."""

    kind: str
    building: int
    cpus: int
    needs: tuple[int, ...] = ()


class Admission:
    """The driver's queue over ``work`` (module docstring). ``admit`` says what to
    start, ``done`` what ended."""

    def __init__(self, work: Sequence[Work]) -> None:
        self.work = list(work)
        self._waiting = [len(w.needs) for w in self.work]
        self._after: dict[int, list[int]] = {}
        for i, w in enumerate(self.work):
            if w.kind not in PRIORITY:
                raise ValueError(f"work {i}: kind {w.kind!r}, allowed: {sorted(PRIORITY)}")
            for n in w.needs:
                if not 0 <= n < len(self.work) or n == i:
                    raise ValueError(f"work {i}: needs {n}, not another work of the list")
                self._after.setdefault(n, []).append(i)
        self._ready: list[tuple[int, int]] = []
        for i, left in enumerate(self._waiting):
            if left == 0:
                self._push(i)
        self.running = 0  # CPUs of the work started and not done
        self.unfinished = len(self.work)

    def _push(self, i: int) -> None:
        heapq.heappush(self._ready, (PRIORITY[self.work[i].kind], i))

    def admit(self, cpus: int) -> list[int]:
        """The work to start now on a pool of ``cpus`` CPUs, in order. With nothing
        running, the first ready work starts even if it needs more than ``cpus`` (so
        the run never waits on the driver; Ray places it or says why not)."""
        out: list[int] = []
        while self._ready:
            i = self._ready[0][1]
            need = self.work[i].cpus
            if self.running > 0 and self.running + need > cpus:
                break  # its CPUs are kept for it: nothing after it starts
            heapq.heappop(self._ready)
            out.append(i)
            self.running += need
        return out

    def done(self, i: int) -> None:
        """Work ``i`` (started) has ended: its CPUs are free, its dependants may be
        ready."""
        self.running -= self.work[i].cpus
        self.unfinished -= 1
        for j in self._after.get(i, ()):
            self._waiting[j] -= 1
            if self._waiting[j] == 0:
                self._push(j)

    @property
    def stuck(self) -> bool:
        """Nothing runs, nothing is ready, and work is left: a dependency cycle."""
        return self.running == 0 and not self._ready and self.unfinished > 0

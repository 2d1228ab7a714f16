"""``rastergen sweep``: many flight plans scored by what an inspector would see.

The engine (``engine``) expands a config's ``sweep:`` section (``rastergen.spec.sweep``)
into plans, flies each (``rastergen.cameras.plans``), scores its views against the
building's surface samples (``surface``, ``score``) with the raster backend's exact
depth pass and writes the tables and the report (``report``). Metrics: ``metrics``
(coverage, GSD, overlap, crack recall) and ``flight`` (time, photo interval, blur).
"""

from rastergen.sweep.engine import PlanResult, SweepResult, SweepSession, run_sweep

__all__ = ["PlanResult", "SweepResult", "SweepSession", "run_sweep"]

"""Structural-analysis options of a run config: the ground motion and its scale.

``record`` picks one of the FEMA P695 records shipped offline (default: far-field
record 15, Manjil 1990 at Abbar, the stand-in for the paper's Tabas 1978 record);
``file`` reads a PEER NGA ``.AT2`` file instead (e.g. the user's own Tabas record);
``stochastic`` generates Kanai-Tajimi filtered white noise with the run's seed.
Every source is scaled to ``pga_g`` (the paper used g/6 to g/4). ``draw`` gives each
building of a dataset its own record and PGA (over a range and a list of records), and
``target`` raises each building's PGA until its damage mix holds a share of a state.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from rastergen.spec.building import FieldProblem, SpecModel


class StochasticMotion(SpecModel):
    duration_s: float = Field(30.0, gt=1, le=300)
    dt_s: float = Field(0.01, gt=0.0005, le=0.05)
    ground_frequency_hz: float = Field(2.5, gt=0.1, le=20, description="Kanai-Tajimi filter")
    ground_damping: float = Field(0.6, gt=0, lt=1)
    rise_s: float = Field(2.0, gt=0, description="envelope build-up (quadratic)")
    strong_s: float = Field(10.0, gt=0, description="strong-motion phase")
    decay_per_s: float = Field(0.3, gt=0, description="exponential decay rate")


RecordSet = Literal["farfield", "nearfield", "nearfield_pulse", "nearfield_no_pulse"]


class RecordChoice(SpecModel):
    """One FEMA P695 record a building's motion may be drawn from."""

    record_set: RecordSet = "farfield"
    record: int = Field(15, ge=1, description="FEMA P695 record id in its set")
    component: Literal["a", "b"] = "a"


class MotionDraw(SpecModel):
    """Each building's own motion: a record drawn uniformly from ``records`` (empty:
    the motion's own source) and a PGA drawn uniformly from ``pga_g``, from the
    building's ``ground_motion/draw`` seed stream (``rastergen.structure.ground_motion
    .building_motion``)."""

    pga_g: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        [1 / 6, 1 / 4], description="[low, high] PGA range in g (the paper: g/6 to g/4)"
    )
    records: list[RecordChoice] = Field(default_factory=list)

    @model_validator(mode="after")
    def _range(self) -> MotionDraw:
        lo, hi = self.pga_g
        if not 0 < lo <= hi <= 3.0:
            raise FieldProblem("pga_g", f"[{lo}, {hi}]; allowed: 0 < low <= high <= 3.0")
        return self


class DamageTarget(SpecModel):
    """A damage mix to reach: the PGA of each building is raised by ``step`` (from its
    configured or drawn value, up to ``max_pga_g``) until at least ``share`` of its
    walls, columns and beams are in damage state ``state`` or worse. The states are
    the ones the damage stage then draws (same fragility, same streams), so the
    dataset holds that share exactly; a building that misses it at ``max_pga_g`` keeps
    that PGA and its record says so."""

    state: int = Field(3, ge=1, le=3, description="damage state (1-3)")
    share: float = Field(0.1, gt=0, le=1, description="least share of the components")
    max_pga_g: float = Field(1.0, gt=0, le=3.0, description="the PGA is not raised past this")
    step: float = Field(1.25, gt=1, le=4, description="factor between PGAs tried")


class GroundMotionSpec(SpecModel):
    source: Literal["record", "file", "stochastic"] = "record"
    record_set: RecordSet = "farfield"
    record: int = Field(15, ge=1, description="FEMA P695 record id (15: Manjil, Abbar)")
    component: Literal["a", "b"] = "a"
    file: str | None = Field(None, description="PEER NGA .AT2 file, for source: file")
    stochastic: StochasticMotion = StochasticMotion()
    pga_g: float = Field(0.2, gt=0, le=3.0, description="target peak ground acceleration (g)")
    draw: MotionDraw | None = Field(None, description="per building: record and PGA drawn")
    target: DamageTarget | None = Field(None, description="raise the PGA to reach this mix")


class LocalOptions(SpecModel):
    """The local panel analyses (one per distinct wall type, cached on disk)."""

    enabled: bool = True
    mesh_m: float = Field(0.15, ge=0.025, le=0.5, description="target element size (m)")
    step_mm: float = Field(0.5, gt=0.01, le=10, description="imposed top displacement per step")
    grid: int = Field(128, ge=16, le=1024, description="field samples along the panel width")
    timeout_s: float = Field(600.0, gt=0, le=7200, description="time limit per panel")
    cache_dir: str | None = Field(None, description="null: ~/.cache/rastergen/panels")

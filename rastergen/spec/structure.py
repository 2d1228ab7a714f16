"""Structural-analysis options of a run config: the ground motion and its scale.

``record`` picks one of the FEMA P695 records shipped offline (default: far-field
record 15, Manjil 1990 at Abbar, the stand-in for the paper's Tabas 1978 record);
``file`` reads a PEER NGA ``.AT2`` file instead (e.g. the user's own Tabas record);
``stochastic`` generates Kanai-Tajimi filtered white noise with the run's seed.
Every source is scaled to ``pga_g`` (the paper used g/6 to g/4).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from rastergen.spec.building import SpecModel


class StochasticMotion(SpecModel):
    duration_s: float = Field(30.0, gt=1, le=300)
    dt_s: float = Field(0.01, gt=0.0005, le=0.05)
    ground_frequency_hz: float = Field(2.5, gt=0.1, le=20, description="Kanai-Tajimi filter")
    ground_damping: float = Field(0.6, gt=0, lt=1)
    rise_s: float = Field(2.0, gt=0, description="envelope build-up (quadratic)")
    strong_s: float = Field(10.0, gt=0, description="strong-motion phase")
    decay_per_s: float = Field(0.3, gt=0, description="exponential decay rate")


class GroundMotionSpec(SpecModel):
    source: Literal["record", "file", "stochastic"] = "record"
    record_set: Literal["farfield", "nearfield", "nearfield_pulse", "nearfield_no_pulse"] = (
        "farfield"
    )
    record: int = Field(15, ge=1, description="FEMA P695 record id (15: Manjil, Abbar)")
    component: Literal["a", "b"] = "a"
    file: str | None = Field(None, description="PEER NGA .AT2 file, for source: file")
    stochastic: StochasticMotion = StochasticMotion()
    pga_g: float = Field(0.2, gt=0, le=3.0, description="target peak ground acceleration (g)")


class LocalOptions(SpecModel):
    """The local panel analyses (one per distinct wall type, cached on disk)."""

    enabled: bool = True
    mesh_m: float = Field(0.15, ge=0.025, le=0.5, description="target element size (m)")
    step_mm: float = Field(0.5, gt=0.01, le=10, description="imposed top displacement per step")
    grid: int = Field(128, ge=16, le=1024, description="field samples along the panel width")
    timeout_s: float = Field(600.0, gt=0, le=7200, description="time limit per panel")
    cache_dir: str | None = Field(None, description="null: ~/.cache/rastergen/panels")

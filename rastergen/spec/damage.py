"""Damage-model options of a run config, with the paper's numbers as defaults.

Fragility (section 3.3, Table 3): lognormal curves in interstory drift ratio with
medians 0.125 %, 0.25 % and 0.82 % for DS1-DS3. The paper's Eq. 7 is printed with the
wrong sign (it decreases with drift); rastergen uses the standard form
``P(DS >= ds_i | d) = Phi(ln(d / theta_i) / beta_i)`` that its Figure 17 shows. The
dispersions are not in the text (they come from Chiozzi & Miranda 2017 through
Figure 17); the default 0.5 for every state is a documented choice, within the range
such infill fragilities report.

Damage parameters (Table 4): lognormal with median ``mu`` and dispersion ``beta`` per
damage state DS0-DS3. The probability of exposed rebar per state is not in the paper;
the defaults (0, 0, 0.15, 0.5) are a documented choice.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from rastergen.spec.building import FieldProblem, SpecModel

Four = Annotated[list[float], Field(min_length=4, max_length=4)]
Three = Annotated[list[float], Field(min_length=3, max_length=3)]


class Fragility(SpecModel):
    medians: Three = Field([0.00125, 0.0025, 0.0082], description="IDR medians of DS1-DS3")
    dispersions: Three = Field([0.5, 0.5, 0.5], description="lognormal dispersions beta_i")

    @model_validator(mode="after")
    def _valid(self) -> Fragility:
        for name in ("medians", "dispersions"):
            for k, v in enumerate(getattr(self, name)):
                if not v > 0:
                    raise FieldProblem(f"{name}.{k}", f"{v}; allowed: > 0")
        m = self.medians
        if not m[0] < m[1] < m[2]:
            raise FieldProblem("medians", f"{m}: DS1 < DS2 < DS3 medians required")
        return self


class Lognormal(SpecModel):
    median: Four = Field(description="per damage state DS0-DS3")
    dispersion: Four = Field(description="per damage state DS0-DS3")

    @model_validator(mode="after")
    def _positive(self) -> Lognormal:
        for name in ("median", "dispersion"):
            for k, v in enumerate(getattr(self, name)):
                if not v > 0:
                    raise FieldProblem(f"{name}.{k}", f"{v}; allowed: > 0")
        return self


class DamageParameters(SpecModel):
    """Table 4 of the paper."""

    crack_width_mm: Lognormal = Lognormal(median=[0.01, 2, 3, 5], dispersion=[1.5, 0.15, 0.15, 0.2])
    crack_length_ratio: Lognormal = Lognormal(
        median=[0.01, 0.5, 0.85, 1.0], dispersion=[1.1, 0.2, 0.05, 0.05]
    )
    crack_count: Lognormal = Lognormal(median=[0.01, 3, 6, 12], dispersion=[2, 0.2, 0.15, 0.15])
    spall_radius_ratio: Lognormal = Lognormal(
        median=[0.001, 0.01, 0.03, 0.07], dispersion=[0.5, 0.2, 0.2, 0.15]
    )
    spall_area_ratio: Lognormal = Lognormal(
        median=[0.01, 0.05, 0.12, 0.25], dispersion=[0.3, 0.2, 0.15, 0.2]
    )


class DamageOptions(SpecModel):
    texel_mm: float = Field(5.0, ge=0.5, le=50, description="mask resolution of `damage` (mm)")
    fragility: Fragility = Fragility()
    parameters: DamageParameters = DamageParameters()
    rebar_probability: Four = Field([0.0, 0.0, 0.15, 0.5], description="per DS0-DS3")

    @model_validator(mode="after")
    def _probabilities(self) -> DamageOptions:
        for k, p in enumerate(self.rebar_probability):
            if not 0 <= p <= 1:
                raise FieldProblem(f"rebar_probability.{k}", f"{p}; allowed: 0..1")
        return self

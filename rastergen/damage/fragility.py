"""Damage states from story drift (fragility curves) and damage parameters (Table 4).

``exceedance(d)`` gives ``P(DS >= ds_i | IDR = d) = Phi(ln(d / theta_i) / beta_i)`` for
i = 1..3 (the corrected Eq. 7, see ``rastergen.spec.damage``); the state probabilities
are their differences (curves that cross at extreme drifts are made non-increasing in
i first). ``sample_state`` draws one component's state from its own stream;
``sample_parameters`` draws its Table 4 parameters given that state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from rastergen.spec.damage import DamageOptions, Fragility, Lognormal


def exceedance(fragility: Fragility, drift: float | np.ndarray) -> np.ndarray:
    """(..., 3) P(DS >= ds_i) for i = 1..3 at drift ratio(s) ``drift``."""
    d = np.maximum(np.asarray(drift, np.float64), 1e-12)[..., None]
    p = ndtr(np.log(d / np.asarray(fragility.medians)) / np.asarray(fragility.dispersions))
    return np.minimum.accumulate(p, axis=-1)  # P(>= ds3) <= P(>= ds2) <= P(>= ds1)


def state_probabilities(fragility: Fragility, drift: float | np.ndarray) -> np.ndarray:
    """(..., 4) P(DS = ds_k) for k = 0..3."""
    p = exceedance(fragility, drift)
    ones = np.ones((*p.shape[:-1], 1))
    zeros = np.zeros((*p.shape[:-1], 1))
    upper = np.concatenate([ones, p], axis=-1)
    lower = np.concatenate([p, zeros], axis=-1)
    return upper - lower


def sample_state(fragility: Fragility, drift: float, rng: np.random.Generator) -> int:
    """One damage state (0..3) for a component whose story drifted ``drift``."""
    return int(rng.choice(4, p=state_probabilities(fragility, drift)))


@dataclass(frozen=True)
class DamageParameters:
    state: int
    crack_width_mm: float
    crack_length_ratio: float
    crack_count: int
    spall_radius_ratio: float
    spall_area_ratio: float
    exposed_rebar: bool


def sample_parameters(
    opts: DamageOptions, state: int, rng: np.random.Generator
) -> DamageParameters:
    """Table 4 parameters for one component in damage state ``state``: each lognormal,
    ``median * exp(dispersion * z)``, in a fixed draw order; the length and area ratios
    are capped at 1 (a ratio of the component), the crack count rounded."""
    if state not in (0, 1, 2, 3):
        raise ValueError(f"damage state {state}; allowed: 0..3")
    t = opts.parameters

    def draw(dist: Lognormal) -> float:
        return float(dist.median[state] * np.exp(dist.dispersion[state] * rng.standard_normal()))

    width, length = draw(t.crack_width_mm), draw(t.crack_length_ratio)
    count, radius, area = draw(t.crack_count), draw(t.spall_radius_ratio), draw(t.spall_area_ratio)
    rebar = bool(rng.random() < opts.rebar_probability[state])
    return DamageParameters(
        state, width, min(length, 1.0), round(count), radius, min(area, 1.0), rebar
    )

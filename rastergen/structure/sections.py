"""Reinforcement of the frame members after the paper (section 3.2, Eqs. 4-6).

Longitudinal steel (ACI 318-14 balanced-strain design as the paper prints it)::

    A_r = rho b d                                  (4)
    rho = 0.85 beta (c/d) f'c / f_y                (5), c/d = 0.3, beta = 0.85

with d the effective depth (section depth less the cover). Shear reinforcement: ties
at ``s = max(100 mm, d/3)`` (as printed) with area ``A_v = 3 sqrt(f'c) b s / f_y`` (6),
the ACI expression in psi; in SI units ``3 sqrt(f'c[psi])`` is ``0.249 sqrt(f'c[MPa])``
MPa. Half the longitudinal steel goes into each face of the section.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

C_OVER_D = 0.3
BETA_1 = 0.85


@dataclass(frozen=True)
class Reinforcement:
    depth: float  # m, in the bending plane
    width: float  # m
    cover: float  # m, to the bar centres
    rho: float  # longitudinal ratio, Eq. 5
    area_total: float  # m^2, Eq. 4
    area_per_face: float  # m^2
    tie_spacing: float  # m
    tie_area: float  # m^2 per tie set, Eq. 6


def shear_coefficient_mpa(fc_mpa: float) -> float:
    """``3 sqrt(f'c)`` of ACI (psi units) expressed in MPa for ``f'c`` in MPa."""
    psi_per_mpa = 145.0377
    return 3.0 * np.sqrt(fc_mpa * psi_per_mpa) / psi_per_mpa


def reinforce(
    depth: float, width: float, cover: float, fc_mpa: float, fy_mpa: float
) -> Reinforcement:
    d = depth - cover
    rho = 0.85 * BETA_1 * C_OVER_D * fc_mpa / fy_mpa
    area = rho * width * d
    s = max(0.100, d / 3)
    a_v = shear_coefficient_mpa(fc_mpa) * width * s / fy_mpa
    return Reinforcement(depth, width, cover, rho, area, area / 2, s, a_v)

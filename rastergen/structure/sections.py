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


# -- bar layout ------------------------------------------------------------------------
# Eqs. 4-6 give steel areas; drawing exposed steel needs bars. rastergen picks them the
# way a detailer would: standard metric diameters, at least two bars per face, the
# smallest diameter whose bars still leave a clear spacing of max(25 mm, d_b); ties are
# two-legged hoops of the smallest standard diameter that carries A_v.
BAR_DIAMETERS = (0.012, 0.016, 0.020, 0.025, 0.032)  # m
TIE_DIAMETERS = (0.008, 0.010, 0.012, 0.016)  # m


@dataclass(frozen=True)
class BarRow:
    """The longitudinal bars of one face of a section: ``count`` bars of ``diameter``
    with centres evenly spaced from ``cover`` to ``face_width - cover`` across it."""

    diameter: float  # m
    count: int
    face_width: float  # m
    cover: float  # m, face to bar centres

    @property
    def positions(self) -> np.ndarray:
        return np.linspace(self.cover, self.face_width - self.cover, self.count)

    @property
    def area(self) -> float:
        return self.count * np.pi * self.diameter**2 / 4


def bar_row(area: float, face_width: float, cover: float) -> BarRow:
    """Bars for ``area`` (m^2) across a face ``face_width`` wide (see above)."""
    span = face_width - 2 * cover
    if span <= 0:
        raise ValueError(f"face width {face_width} m leaves no room for bars at cover {cover} m")
    for d in BAR_DIAMETERS:
        n = max(2, int(np.ceil(area / (np.pi * d**2 / 4) - 1e-9)))
        if span / (n - 1) - d >= max(0.025, d):
            return BarRow(d, n, face_width, cover)
    d = BAR_DIAMETERS[-1]
    return BarRow(d, max(2, int(np.ceil(area / (np.pi * d**2 / 4) - 1e-9))), face_width, cover)


def tie_diameter(tie_area: float, legs: int = 2) -> float:
    """Smallest standard tie diameter whose ``legs`` carry ``tie_area`` (m^2)."""
    for d in TIE_DIAMETERS:
        if legs * np.pi * d**2 / 4 >= tie_area - 1e-12:
            return d
    return TIE_DIAMETERS[-1]

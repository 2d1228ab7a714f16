"""Every numeric tolerance of rastergen, in one commented place."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    #: two components may share faces but must not overlap by more than this volume (m^3);
    #: 1 cm^3 is far below anything a renderer or an FE model could notice
    overlap_volume: float = 1e-6
    #: texel density on every component may deviate from the nominal value by this fraction
    texel_density: float = 0.05
    #: facade wall area against the analytic value (relative)
    facade_area: float = 0.005


TOL = Tolerances()

#: Narrowest masonry pier left beside an opening (m): a thinner sliver is not a wall.
MIN_PIER = 0.10
#: Lowest clear story height (floor to beam soffit) that still holds a wall panel (m).
MIN_CLEAR_HEIGHT = 1.8
#: Gutter between charts in a component's texture atlas (texels), so that filtering
#: and mipmaps of one face never bleed into another.
ATLAS_GUTTER_TEXELS = 4

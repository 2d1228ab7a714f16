"""Constants that Python, the GLSL shaders and the Cycles worker share, defined once here.

The shaders never spell these numbers: ``rastergen.render.shaders`` prepends every
entry of ``SHARED`` to each program as ``#define NAME literal`` (typed: ``3u`` for a
uint, ``0.75`` for a float). The Cycles worker runs in Blender's Python and imports
nothing of rastergen: it reads the same table from the ``constants`` field of the
scene JSON that ``rastergen.render.cycles.export_scene`` writes (``worker_constants``).

This is the bottom layer: it imports only the label sets (``rastergen.labels``), never
a pipeline stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from rastergen.labels import DAMAGE

#: DAMAGE label ids by name (none, crack, spall, rebar), from the one label table.
DAMAGE_ID: dict[str, int] = {lab.name: lab.id for lab in DAMAGE.labels}

#: The label pass's render targets, in the order of ``shaders/label.glsl``'s output
#: locations (target k is colour attachment k); GLSL names them ``LOC_<NAME>``. Normals
#: come last: a frame without them draws into the targets before them only (the GL
#: drops the output that has no attachment), and writes 16 bytes a pixel less.
LABEL_TARGETS: tuple[str, ...] = (
    "component_class",
    "instance",
    "damage_state",
    "damage",
    "depth",
    "scene",
    "normals",
)

#: Materials smoother than this reflect the sky itself (the PBR shader's GLOSSY variant,
#: whose reflection blends to the blurred sky as roughness reaches it).
GLOSSY_BELOW = 0.3

# Crack distance fields (rastergen.materials.cracks, shaders/common/crack.glsl).
#: A point is in a crack only with a cell corner within half width + this of a line
#: (texels); > sqrt(2) / 2, the farthest any point of a cell is from its nearest corner.
CORNER_SLACK = 0.75
#: The four corners' feet on the centre line must lie within this of each other
#: (texels); > sqrt(2), the most the feet of one straight line span from one cell.
FOOT_SPREAD = 1.6
#: 8-bit storage of an offset o (texels) in a field of range r: round(o / r * STEPS) + ZERO.
CRACK_ZERO = 128
CRACK_STEPS = 127
#: The stored value of "no crack near": both axes at + range.
CRACK_FAR = CRACK_ZERO + CRACK_STEPS
#: The local width of a crack: its sampled half width times a factor stored per texel
#: (the factor at the texel's foot on the centre line) as round(factor * WIDTH_STEPS).
CRACK_WIDTH_STEPS = 100
#: The factor's bounds: at most this wide (x the sampled width), a tip this thin.
CRACK_WIDTH_MAX = 1.6
CRACK_WIDTH_TIP = 0.15
#: A crack's opening seen from outside, a dark cavity deeper towards its centre line:
#: linear albedo factor CRACK_ALBEDO on the line, CRACK_ALBEDO_RIM at the lips, between
#: them quadratic in the distance across (the mean over the width: ALBEDO + (RIM -
#: ALBEDO) / 3).
CRACK_ALBEDO = 0.05
CRACK_ALBEDO_RIM = 0.4
#: The chipped lips beside a crack: a zone CRACK_LIP x the local half width x the local
#: width factor wide (chips where the crack opens wide), lighter by up to CRACK_LIP_LIGHT.
CRACK_LIP = 0.6
CRACK_LIP_LIGHT = 0.15
#: Slope of a crack's lips towards its centre line (normal tilt in the image shader).
CRACK_TILT = 0.8

# Spall outlines below a texel (rastergen.damage.masks.spall_field, shaders/common/cut.glsl).
#: The base map's alpha holds a texel's DAMAGE id in its low SPALL_ID_BITS bits and above
#: them the signed distance d (texels, positive inside) from its centre to the spalls'
#: outline as round(SPALL_ZERO + d * SPALL_STEPS) in [0, 2 ** (8 - SPALL_ID_BITS) - 1]. A
#: point is a hole (spall or rebar, in every pass) where the bilinear interpolation of its
#: cell's four stored values exceeds SPALL_ZERO; a spall texel stores more, any other
#: texel at most SPALL_ZERO, so at a texel centre the hole is its label.
SPALL_ID_BITS = 2
SPALL_ZERO = 32
SPALL_STEPS = 16

#: The ACES filmic tone curve (Narkowicz 2015 fit) of every backend's output transform:
#: y = x (A x + B) / (x (C x + D) + E) (``core.colour.tonemap_srgb8``,
#: ``shaders/common/tonemap.glsl``).
ACES_A, ACES_B, ACES_C, ACES_D, ACES_E = 2.51, 0.03, 2.43, 0.59, 0.14

#: fBm octaves of the sky's cloud noise (``core.sky.cloud_noise``,
#: ``shaders/common/sky.glsl``): a compile-time loop bound, which the compiler unrolls.
CLOUD_OCTAVES = 5

#: The sky's low band, from the horizon up to SKY_LOW_DEG (rastergen.render.bake,
#: shaders/pbr.glsl): its visibility is baked apart from the sky above it. In a street
#: the neighbours across it hide the low sky first, and a clear sky is brightest there
#: (near the horizon and, under a low sun, around the sun): one visibility for the whole
#: sky lit the lower floors of a street's walls with the low sky they do not see.
SKY_LOW_DEG = 15.0
SKY_LOW_Z = math.sin(math.radians(SKY_LOW_DEG))  # the band's highest up component

GlslType = Literal["int", "uint", "float"]


@dataclass(frozen=True)
class Shared:
    """One shared constant: its GLSL ``#define`` name, value and GLSL literal type."""

    name: str
    value: int | float
    glsl: GlslType


# Windows (rastergen.render.windows, shaders/common/window.glsl).
#: What clean glass lets through at normal incidence besides its reflection.
GLASS_TRANSMISSION = 0.85
#: The curtain layer's distance behind the glass, metres.
CURTAIN_DEPTH = 0.1
#: The share of the room behind it that a net curtain hides.
NET_COVER = 0.6
#: A mirrored ray's march through the environment map (rastergen.render.windows): its
#: points, evenly spaced along the chord their directions from the capture point draw
#: on the map, out to this many times the glass's distance from the capture point.
ENV_MARCH_STEPS = 12
ENV_MARCH_REACH = 16.0

SHARED: tuple[Shared, ...] = (
    *(Shared(f"DAMAGE_{name.upper()}", i, "uint") for name, i in DAMAGE_ID.items()),
    *(Shared(f"LOC_{name.upper()}", k, "int") for k, name in enumerate(LABEL_TARGETS)),
    Shared("GLOSSY_BELOW", GLOSSY_BELOW, "float"),
    Shared("SKY_LOW_Z", SKY_LOW_Z, "float"),
    Shared("CORNER_SLACK", CORNER_SLACK, "float"),
    Shared("FOOT_SPREAD", FOOT_SPREAD, "float"),
    Shared("CRACK_ZERO", CRACK_ZERO, "float"),
    Shared("CRACK_STEPS", CRACK_STEPS, "float"),
    Shared("CRACK_WIDTH_STEPS", CRACK_WIDTH_STEPS, "float"),
    Shared("CRACK_WIDTH_MAX", CRACK_WIDTH_MAX, "float"),
    Shared("CRACK_ALBEDO", CRACK_ALBEDO, "float"),
    Shared("CRACK_ALBEDO_RIM", CRACK_ALBEDO_RIM, "float"),
    Shared("CRACK_LIP", CRACK_LIP, "float"),
    Shared("CRACK_LIP_LIGHT", CRACK_LIP_LIGHT, "float"),
    Shared("CRACK_TILT", CRACK_TILT, "float"),
    Shared("GLASS_TRANSMISSION", GLASS_TRANSMISSION, "float"),
    Shared("CURTAIN_DEPTH", CURTAIN_DEPTH, "float"),
    Shared("NET_COVER", NET_COVER, "float"),
    Shared("ENV_MARCH_STEPS", ENV_MARCH_STEPS, "int"),
    Shared("ENV_MARCH_REACH", ENV_MARCH_REACH, "float"),
    Shared("SPALL_ID_BITS", SPALL_ID_BITS, "uint"),
    Shared("SPALL_ZERO", SPALL_ZERO, "float"),
    Shared("SPALL_STEPS", SPALL_STEPS, "float"),
    Shared("ACES_A", ACES_A, "float"),
    Shared("ACES_B", ACES_B, "float"),
    Shared("ACES_C", ACES_C, "float"),
    Shared("ACES_D", ACES_D, "float"),
    Shared("ACES_E", ACES_E, "float"),
    Shared("CLOUD_OCTAVES", CLOUD_OCTAVES, "int"),
)


def worker_constants() -> dict[str, int | float]:
    """The shared constants as the Cycles worker reads them from the scene JSON."""
    return {c.name: c.value for c in SHARED}

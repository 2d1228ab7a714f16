"""Procedural PBR texture layers, vectorised, seeded, at a physical scale.

Every generator works on a ``Surface``: the texels of one component's texture atlas
with, per texel, its chart-local coordinates ``a, b`` (mm, as ``rastergen.geometry``'s
charts: ``a`` along the chart's u, ``b`` along its v) and its world height ``z`` (m).
Images are in atlas orientation (row = ``v`` texel, row 0 at ``v = 0``), as
``rastergen.damage.building.atlas_layer``; scene textures flip them at the end.

A ``Layer`` is base colour (linear RGB), roughness, metallic and height (mm relative to
the layer's nominal surface, negative into it). Layers:

* ``concrete``: the building's concrete colour, two scales of fractal noise, pores
  (sparse small pits), formwork board joints every ``board_mm`` across the member.
* ``masonry``: running bond at the spec's brick size and mortar joint, courses along
  ``b`` (up on walls), every other course shifted half a brick; per-brick colour and
  height variation from the component's stream, recessed mortar, worn edges.
* ``plaster``: cement stucco, fine fractal relief.
* ``paint``: the finish colour over plaster or concrete, near-uniform roughness; dirt
  (``dirt``): grime rising from the ground (an exponential in world height) and
  rain-wash stains (``Streak``: noise stretched along ``b``, fading down from the edge
  that sheds the water: a sill, its ends, the roof edge).
* hard negatives, edges that are not damage: ``formwork`` panel joints and tie holes
  on formed concrete, ``sealant`` joints where infill meets a column.
* ``fracture``: the rough, darker surface of a spall or crack wall, for concrete and
  for brick.
* ``rust``: the exposed steel of bars and ties (rust colour, partly metallic).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from rastergen.core.colour import hex_to_linear
from rastergen.geometry import Component
from rastergen.geometry.mesh import texel_count


@dataclass(frozen=True)
class Layer:
    base: np.ndarray  # (H, W, 3) float32 linear RGB in [0, 1]
    roughness: np.ndarray  # (H, W) float32 in [0, 1]
    metallic: np.ndarray  # (H, W) float32 in [0, 1]
    height_mm: np.ndarray  # (H, W) float32

    def crop(self, window: tuple[slice, slice]) -> Layer:
        return Layer(
            self.base[window], self.roughness[window], self.metallic[window], self.height_mm[window]
        )

    def paste(self, window: tuple[slice, slice], mask: np.ndarray, other: Layer) -> None:
        """In place: ``other`` (the size of ``window``) where ``mask`` inside ``window``."""
        for mine, theirs in (
            (self.base, other.base),
            (self.roughness, other.roughness),
            (self.metallic, other.metallic),
            (self.height_mm, other.height_mm),
        ):
            mine[window][mask] = theirs[mask]

    def where(self, mask: np.ndarray, other: Layer) -> Layer:
        """This layer, with ``other`` where ``mask``."""
        m = mask[..., None]
        return Layer(
            np.where(m, other.base, self.base),
            np.where(mask, other.roughness, self.roughness),
            np.where(mask, other.metallic, self.metallic),
            np.where(mask, other.height_mm, self.height_mm),
        )


@dataclass(frozen=True)
class Surface:
    """The texels of a component's atlas with their chart coordinates."""

    shape: tuple[int, int]  # (rows, cols) = (atlas height, atlas width)
    texel_mm: float
    a_mm: np.ndarray  # (H, W) float32, chart-local, 0 outside charts
    b_mm: np.ndarray
    z_m: np.ndarray  # (H, W) float32 world height
    chart: np.ndarray  # (H, W) int16 chart index, -1 outside charts


def surface(comp: Component, coarsen: int = 1) -> Surface:
    """The texels of ``comp``'s atlas, or of an image ``coarsen`` times coarser over the
    same atlas (the UVs are fractions of the atlas, so any image size maps onto it: a
    component seen only from afar can carry a smaller texture)."""
    k = max(1, int(coarsen))
    w, h = comp.atlas_size
    texel_m = comp.texel_mm / 1000
    shape = (-(-h // k), -(-w // k))
    a = np.zeros(shape, np.float32)
    b = np.zeros(shape, np.float32)
    z = np.zeros(shape, np.float32)
    chart = np.full(shape, -1, np.int16)
    for n, c in enumerate(comp.charts):
        cw, ch = texel_count(c.size[0], texel_m), texel_count(c.size[1], texel_m)
        x0, y0 = c.offset
        cols = np.arange(x0 // k, -(-(x0 + cw) // k))
        rows = np.arange(y0 // k, -(-(y0 + ch) // k))
        la = (((cols + 0.5) * k - x0) * comp.texel_mm).astype(np.float32)
        lb = (((rows + 0.5) * k - y0) * comp.texel_mm).astype(np.float32)
        window = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        a[window] = la[None, :]
        b[window] = lb[:, None]
        z[window] = c.origin[2] + (la[None, :] * c.u[2] + lb[:, None] * c.v[2]) / 1000
        chart[window] = n
    return Surface(shape, comp.texel_mm * k, a, b, z, chart)


def crop(s: Surface, window: tuple[slice, slice]) -> Surface:
    """The texels of ``s`` inside ``window`` (row and column slices)."""
    sub = s.a_mm[window]
    return Surface(sub.shape, s.texel_mm, sub, s.b_mm[window], s.z_m[window], s.chart[window])


def value_noise(shape: tuple[int, int], cell_texels: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) float32 about in [0, 1] (bicubic overshoots a little): a random lattice of
    ``cell_texels`` spacing."""
    h, w = shape
    cell = max(cell_texels, 1.0)
    lattice = rng.random((int(h / cell) + 3, int(w / cell) + 3)).astype(np.float32)
    up = cv2.resize(
        lattice,
        (round(lattice.shape[1] * cell), round(lattice.shape[0] * cell)),
        interpolation=cv2.INTER_CUBIC if cell > 1 else cv2.INTER_NEAREST,
    )
    return up[:h, :w]


def fbm(
    shape: tuple[int, int],
    texel_mm: float,
    scale_mm: float,
    rng: np.random.Generator,
    octaves: int = 4,
    gain: float = 0.5,
) -> np.ndarray:
    """(H, W) float32 fractal noise, mean about 0, values about in [-1, 1]: octaves of
    value noise from features ``scale_mm`` across down to ``scale_mm / 2^(octaves-1)``
    (octaves finer than a texel are skipped: they would only alias)."""
    total = np.zeros(shape, np.float32)
    amp, norm = 1.0, 0.0
    for o in range(octaves):
        cell = scale_mm / 2**o / texel_mm
        if cell < 1.0:
            break
        total += amp * (2 * value_noise(shape, cell, rng) - 1)
        norm += amp
        amp *= gain
    return total / max(norm, 1e-6)


def hex_linear(colour: str) -> np.ndarray:
    return hex_to_linear(colour).astype(np.float32)


def _layer(base: np.ndarray, rough: np.ndarray, metal: np.ndarray, height: np.ndarray) -> Layer:
    return Layer(
        np.clip(base, 0, 1).astype(np.float32),
        np.clip(rough, 0, 1).astype(np.float32),
        np.clip(metal, 0, 1).astype(np.float32),
        height.astype(np.float32),
    )


def concrete(
    s: Surface, colour: np.ndarray, rng: np.random.Generator, board_mm: float = 180.0
) -> Layer:
    t = s.texel_mm
    tone = 0.10 * fbm(s.shape, t, 400.0, rng) + 0.05 * fbm(s.shape, t, 40.0, rng)
    # pores: sparse pits a few mm across
    pits = value_noise(s.shape, max(1.0, 3.0 / t), rng) > 0.985
    # formwork board joints across the member: lines of constant a every board_mm
    joint = np.abs(((s.a_mm + board_mm / 2) % board_mm) - board_mm / 2) < max(t, 1.5)
    base = colour[None, None, :] * (1 + tone[..., None])
    base = np.where((pits | joint)[..., None], base * 0.8, base)
    height = 0.4 * fbm(s.shape, t, 30.0, rng) - 1.5 * pits - 0.5 * joint
    rough = 0.85 + 0.08 * fbm(s.shape, t, 200.0, rng)
    return _layer(base, rough, np.zeros(s.shape), height)


def formwork(
    s: Surface,
    layer: Layer,
    panel_mm: tuple[float, float],
    along_a: np.ndarray,
    size_mm: np.ndarray,
    formed: np.ndarray,
    painted: bool,
) -> Layer:
    """Formwork panel joints and tie holes on the ``formed`` charts of a concrete member
    (hard negatives: long straight edges and small dark holes that are not damage).
    Per chart (index = chart id): ``along_a`` whether its ``a`` runs along the member's
    axis, ``size_mm`` its (a, b) extent, ``formed`` whether it was cast against
    formwork (not a trowelled top). Joints every ``panel_mm[0]`` across the member and
    ``panel_mm[1]`` along it leave a fine grout ridge; tie holes (25 mm) sit mid-panel
    across (one row on a face narrower than 1.5 panels) every half panel along. Paint
    fills them a little: less colour, shallower. Draws nothing from a random stream."""
    t = s.texel_mm
    k = np.clip(s.chart, 0, None)
    on = (s.chart >= 0) & formed[k]
    flip = along_a[k]
    across, along = np.where(flip, s.b_mm, s.a_mm), np.where(flip, s.a_mm, s.b_mm)
    width = np.where(flip, size_mm[k, 1], size_mm[k, 0])
    pw, ph = panel_mm
    half = max(1.5, 0.6 * t)  # a joint is a texel wide at least, so that it survives
    d_across = np.abs(((across + pw / 2) % pw) - pw / 2)
    d_along = np.abs(((along + ph / 2) % ph) - ph / 2)
    joint = on & (
        ((d_across < half) & (across > pw / 2) & (across < width - half))
        | ((d_along < half) & (along > ph / 2))
    )
    centre = np.where(width < 1.5 * pw, width / 2, (np.floor(across / pw) + 0.5) * pw)
    step = ph / 2
    r = np.hypot(across - centre, along - (np.floor(along / step) + 0.5) * step)
    radius = max(12.5, t)
    tie = on & (r < radius) & (along > step / 2)
    dark = 0.93 if painted else 0.78
    shade = np.where(joint, dark, 1.0) * np.where(tie, dark - 0.25 * (1 - r / radius), 1.0)
    depth = (2.0 if painted else 7.0) * np.clip(1 - r / radius, 0, 1)
    height = layer.height_mm + np.where(joint, 0.4, 0.0) - np.where(tie, depth, 0.0)
    rough = layer.roughness + np.where(joint | tie, 0.05, 0.0)
    return _layer(layer.base * shade[..., None], rough, layer.metallic, height)


def sealant(s: Surface, layer: Layer, joints: Sequence[tuple[int, float]]) -> Layer:
    """Vertical sealant joints (hard negatives: a dark line beside a column): per
    (chart, a mm) a strip 12 mm wide of grey elastomer, satin, tooled 1 mm concave.
    Draws nothing from a random stream."""
    half = max(6.0, 0.6 * s.texel_mm)
    strip = np.zeros(s.shape, bool)
    for k, a in joints:
        strip |= (s.chart == k) & (np.abs(s.a_mm - a) < half)
    grey = np.array([0.16, 0.16, 0.17], np.float32)
    base = np.where(strip[..., None], grey, layer.base)
    rough = np.where(strip, 0.45, layer.roughness)
    height = np.where(strip, layer.height_mm - 1.0, layer.height_mm)
    return _layer(base, rough, layer.metallic, height)


def masonry(
    s: Surface,
    colour: np.ndarray,
    mortar_colour: np.ndarray,
    brick_mm: tuple[float, float],
    joint_mm: float,
    rng: np.random.Generator,
) -> Layer:
    """Running bond (see the module docstring); ``brick_mm`` = (length, height)."""
    length, course = brick_mm[0] + joint_mm, brick_mm[1] + joint_mm
    row = (s.b_mm // course).astype(np.int32)
    shift = (row & 1).astype(np.float32) * np.float32(length / 2)
    col = ((s.a_mm + shift) // length).astype(np.int32)
    la = s.a_mm + shift - col.astype(np.float32) * np.float32(length)  # inside the module
    lb = s.b_mm - row.astype(np.float32) * np.float32(course)
    mortar = (la > brick_mm[0]) | (lb > brick_mm[1])
    # per-brick variation: a random table indexed by a hash of (row, col)
    table = rng.normal(0, 1, (4096, 2)).astype(np.float32)
    key = (row * 92821 + col * 68917) & 4095
    shade, bump = table[key, 0], table[key, 1]
    grain = fbm(s.shape, s.texel_mm, 25.0, rng)
    base = colour[None, None, :] * (1 + 0.12 * shade[..., None] + 0.06 * grain[..., None])
    base = np.where(
        mortar[..., None], mortar_colour[None, None, :] * (1 + 0.05 * grain[..., None]), base
    )
    edge = np.minimum(np.minimum(la, brick_mm[0] - la), np.minimum(lb, brick_mm[1] - lb))
    worn = np.clip(edge / 4.0, 0, 1)  # brick edges rounded over 4 mm
    height = np.where(mortar, -4.0, -1.0 * (1 - worn) + 0.5 * bump + 0.3 * grain)
    rough = np.where(mortar, 0.95, 0.8 + 0.05 * grain)
    return _layer(base, rough, np.zeros(s.shape), height)


def plaster(s: Surface, colour: np.ndarray, rng: np.random.Generator) -> Layer:
    t = s.texel_mm
    relief = fbm(s.shape, t, 60.0, rng)
    base = colour[None, None, :] * (
        1 + 0.04 * relief[..., None] + 0.03 * fbm(s.shape, t, 600.0, rng)[..., None]
    )
    return _layer(base, 0.9 + 0.05 * relief, np.zeros(s.shape), 0.3 * relief)


def paint(s: Surface, under: Layer, colour: np.ndarray, rng: np.random.Generator) -> Layer:
    """Paint over ``under``: its colour and sheen, the relief of what it covers."""
    t = s.texel_mm
    tone = 0.03 * fbm(s.shape, t, 800.0, rng)
    base = colour[None, None, :] * (1 + tone[..., None])
    return _layer(base, 0.7 + 0.05 * fbm(s.shape, t, 300.0, rng), under.metallic, under.height_mm)


@dataclass(frozen=True)
class Streak:
    """Rain-wash running down a chart from an edge that sheds water: texels of chart
    ``chart`` with ``a0 < a < a1`` (mm) below ``top`` (b, mm), fading over ``fade``
    mm, at ``strength`` (1: the stain under a sill)."""

    chart: int
    a0: float
    a1: float
    top: float
    fade: float = 600.0
    strength: float = 1.0


def dirt(
    s: Surface,
    layer: Layer,
    rng: np.random.Generator,
    ground_z: float = 0.0,
    streaks: Sequence[Streak] = (),
) -> Layer:
    """Grime rising from the ground and rain-wash stains (``Streak``): below sills,
    stronger and longer from a sill's ends, down from the roof edge."""
    t = s.texel_mm
    grime = np.exp(-np.clip(s.z_m - ground_z, 0, None) / 0.35) * (
        0.6 + 0.4 * value_noise(s.shape, 150 / t, rng)
    )
    streak = np.zeros(s.shape, np.float32)
    if streaks:
        stripes = value_noise(s.shape, max(1.0, 25 / t), rng)  # fine across, then
        along = cv2.blur(stripes, (1, max(1, round(300 / t))))  # stretched along b
        runs = np.clip(2 * along - 0.6, 0, 1)
        for st in streaks:
            on = (s.chart == st.chart) & (s.a_mm > st.a0) & (s.a_mm < st.a1) & (s.b_mm < st.top)
            fade = st.strength * np.exp(-np.clip(st.top - s.b_mm, 0, None) / st.fade)
            streak = np.where(on, np.maximum(streak, fade * runs), streak)
        streak = np.clip(streak, 0, 1)
    darken = 1 - 0.35 * grime - 0.3 * streak
    grey = np.array([0.09, 0.085, 0.075], np.float32)
    base = layer.base * darken[..., None] + grey * (1 - darken[..., None]) * 0.5
    rough = layer.roughness + 0.1 * (grime + streak)
    return _layer(base, rough, layer.metallic, layer.height_mm)


def fracture(s: Surface, core: Layer, rng: np.random.Generator) -> Layer:
    """The broken surface of a spall or crack: the core material, darker and rougher,
    with coarse relief."""
    relief = fbm(s.shape, s.texel_mm, 15.0, rng)
    base = core.base * (0.62 + 0.12 * relief[..., None])
    return _layer(base, np.full(s.shape, 0.97), core.metallic, core.height_mm + 2.0 * relief)


def rust(s: Surface, rng: np.random.Generator) -> Layer:
    spots = fbm(s.shape, s.texel_mm, 12.0, rng)
    base = np.array([0.19, 0.075, 0.03], np.float32)[None, None, :] * (1 + 0.3 * spots[..., None])
    return _layer(
        base, 0.6 + 0.2 * spots, np.clip(0.62 + 0.15 * spots, 0.45, 0.8), np.zeros(s.shape)
    )


def glass(s: Surface, rng: np.random.Generator) -> Layer:
    """Window glass: dark (what lies behind is not modelled), glossy, with a faint haze
    of dirt that roughens it towards the bottom of the pane."""
    t = s.texel_mm
    haze = np.clip(0.5 + fbm(s.shape, t, 200.0, rng), 0, 1) * np.exp(-s.b_mm / 600.0)
    base = np.array([0.02, 0.025, 0.03], np.float32)[None, None, :] * (1 + 0.6 * haze[..., None])
    return _layer(base, 0.6 + 0.4 * haze, np.zeros(s.shape), np.zeros(s.shape))


def painted_frame(s: Surface, colour: np.ndarray, rng: np.random.Generator) -> Layer:
    """Painted window frames and doors' metal: near-uniform colour, satin sheen."""
    tone = 0.04 * fbm(s.shape, s.texel_mm, 150.0, rng)
    base = colour[None, None, :] * (1 + tone[..., None])
    return _layer(base, 0.45 + 0.05 * tone, np.zeros(s.shape), np.zeros(s.shape))


def wood(s: Surface, colour: np.ndarray, rng: np.random.Generator) -> Layer:
    """A wooden door: grain running along ``b`` (noise stretched 20:1), satin varnish."""
    fine = value_noise(s.shape, max(1.0, 4.0 / s.texel_mm), rng)
    grain = cv2.blur(fine, (1, max(1, round(80.0 / s.texel_mm)))) - 0.5
    tone = 0.06 * fbm(s.shape, s.texel_mm, 300.0, rng)
    base = colour[None, None, :] * (1 + 0.35 * grain[..., None] + tone[..., None])
    return _layer(base, 0.55 + 0.1 * grain, np.zeros(s.shape), 0.2 * grain)


def painted_steel(s: Surface, colour: np.ndarray, rng: np.random.Generator) -> Layer:
    """Railings: painted steel with rust breaking through in patches."""
    patches = fbm(s.shape, s.texel_mm, 40.0, rng) > 0.6  # a few per cent of the surface
    paint_layer = painted_frame(s, colour, rng)
    return paint_layer.where(patches, rust(s, rng))

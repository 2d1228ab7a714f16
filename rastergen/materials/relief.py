"""Spalls as real depressions: a relief mesh behind each spalled face.

A damaged component's face mesh is drawn with its spall (and rebar) texels cut out
(``SceneMesh.cut``: every pass discards them by the same test of the spall field, whose
outline runs below a texel), and the relief mesh fills the hole from behind: a grid over
the spalled texels of each sheet and the texels beside them (where the outline can run),
``step`` texels a cell (``relief_step``: about 3 cm), every cell holding a spalled texel
kept, each corner sunk along the face's inward normal by the mean spall depth of the
texels around it (at least ``floor_mm``, so that beside the hole the face always wins
the depth test); corners within a cell of the spall's rim (``Masks.spall_rim``, where
only the finish broke off) sit on the rim's ledge, so the relief steps from the ledge
down into the cavity. It carries
the component's own UVs, material and labels, so its colour, normal map and damage
label are the texture's; only the geometry changes, and it changes the depth pass too:
a spall reads as a hole at grazing angles and its depth is that of its floor.
"""

from __future__ import annotations

import cv2
import numpy as np

from rastergen.core.primitives import cylinder
from rastergen.core.scene import Lod
from rastergen.damage.building import ComponentDamage
from rastergen.damage.members import face_frame, member_section
from rastergen.geometry import Component

#: the relief's cell: about this many millimetres, at least ``MIN_STEP`` texels
CELL_MM, MIN_STEP = 30.0, 3
#: the least depth of a relief's corner (mm): beside the hole the face wins the depth test
FLOOR_MM = 2.0


def relief_step(texel_mm: float) -> int:
    """Texels per relief cell at ``texel_mm``: cells of about ``CELL_MM``, so that the
    finish's ledge (``rastergen.damage.masks.RIM_MM``) spans about a cell. (2 cm cells
    doubled the quickstart's triangles, to 440,000, and cost a tenth of a 1080p frame.)"""
    return max(MIN_STEP, round(CELL_MM / texel_mm))


#: a relief's coarser levels (``SceneMesh.coarser``): cells this many times the finest
#: level's, each drawn where the level before it would show its cells smaller than
#: ``LOD_PX`` pixels (3 cm cells come out at 1-2 pixels in the quickstart's ground and
#: UAV views, and llvmpipe shades each visible pixel's quad once per triangle over it;
#: 6 px: 1.14x the frame before issue 17, against 1.16x at 5 px and about 1.19x at 4,
#: for close-up FLIP against Cycles of 0.129 and 0.139 instead of 0.120 and 0.131)
LOD_FACTORS, LOD_PX = (2, 4), 6.0


def relief_levels(
    comp: Component, damage: ComponentDamage
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[Lod, ...]] | None:
    """``comp``'s relief (``spall_relief``) and its coarser levels (the same grid at
    ``LOD_FACTORS`` times the step), each level with the pixels a metre below which it
    is drawn; None without spalls. The texels the cut can open are found once for all
    levels (``openable``: most of a relief's cost)."""
    step = relief_step(comp.texel_mm)
    opened = _opened(damage)
    base = _relief(comp, damage, step, FLOOR_MM, opened)
    if base is None:
        return None
    cell = step * comp.texel_mm / 1000  # metres
    out = []
    for factor in LOD_FACTORS:
        level = _relief(comp, damage, step * factor, FLOOR_MM, opened)
        assert level is not None  # the same spalls as the finest level's
        out.append(Lod(LOD_PX / cell, *level))
        cell = step * factor * comp.texel_mm / 1000
    return base, tuple(out)


def _opened(damage: ComponentDamage) -> list[np.ndarray | None]:
    """Per sheet, the texels the cut can open (``openable``; rows as v texels), or None
    for a sheet without spalls."""
    out: list[np.ndarray | None] = []
    for sheet in damage.sheets:
        spall = sheet.masks.spall[::-1]  # row = v texel
        field = sheet.masks.spall_field
        if not spall.any():
            out.append(None)
        else:
            out.append(spall if field is None else openable(field[::-1], spall))
    return out


def _corner_depths(
    depth: np.ndarray, spall: np.ndarray, rim: np.ndarray | None, step: int
) -> np.ndarray:
    """(h + 1, w + 1) mm at the texel corners: the mean of the (up to 4) texels that
    share the corner; with a ``rim``, every corner within about a cell of a texel that
    is not cavity (the rim, or outside the spall) sits on the ledge (the rim's depth), so
    that the ledge is flat over at least one cell before the cavity drops."""
    h, w = depth.shape
    d = np.zeros((h + 2, w + 2), np.float32)
    d[1:-1, 1:-1] = depth
    corner = (d[:-1, :-1] + d[1:, :-1] + d[:-1, 1:] + d[1:, 1:]) / 4
    if rim is None or not rim.any():
        return corner
    cavity = np.zeros((h + 2, w + 2), np.uint8)
    cavity[1:-1, 1:-1] = spall & ~rim
    whole = (cavity[:-1, :-1] & cavity[1:, :-1] & cavity[:-1, 1:] & cavity[1:, 1:]).astype(np.uint8)
    deep = cv2.erode(whole, np.ones((step + 1, step + 1), np.uint8)) > 0
    return np.where(deep, corner, np.float32(depth[rim].max()))


def openable(field: np.ndarray, spall: np.ndarray, scale: int = 8) -> np.ndarray:
    """(H, W) bool: the texels the cut can open (the spall's, and those beside it where
    the spall field interpolated bilinearly between texel centres, as the shaders do,
    exceeds zero somewhere: sampled ``scale`` x ``scale`` times per texel)."""
    out = spall.copy()
    near = cv2.dilate(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    if not near.any():
        return out
    rows, cols = np.nonzero(near)
    r0, r1 = max(0, rows.min() - 1), min(spall.shape[0], rows.max() + 2)
    c0, c1 = max(0, cols.min() - 1), min(spall.shape[1], cols.max() + 2)
    sub = field[r0:r1, c0:c1].astype(np.float32)
    h, w = sub.shape
    fine = cv2.resize(sub, (w * scale, h * scale), interpolation=cv2.INTER_LINEAR)
    top = fine.reshape(h, scale, w, scale).max(axis=(1, 3))
    # a margin for the 8-bit field the shaders read (1 / SPALL_STEPS texel steps)
    out[r0:r1, c0:c1] |= near[r0:r1, c0:c1] & (top > -0.125)
    return out


def spall_relief(
    comp: Component,
    damage: ComponentDamage,
    step: int | None = None,
    floor_mm: float = FLOOR_MM,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(vertices (V, 3) float32, normals (V, 3) float32, uvs (V, 2) float32, faces (F, 3)
    uint32) of the relief behind ``comp``'s spalls, or None without spalls; ``step``
    texels a cell (None: ``relief_step``)."""
    step = relief_step(comp.texel_mm) if step is None else step
    return _relief(comp, damage, step, floor_mm, _opened(damage))


def _relief(
    comp: Component,
    damage: ComponentDamage,
    step: int,
    floor_mm: float,
    opened: list[np.ndarray | None],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """``spall_relief`` at ``step`` with the sheets' ``_opened`` texels."""
    charts = {c.name: c for c in comp.charts}
    atlas = np.asarray(comp.atlas_size, np.float64)
    t = comp.texel_mm / 1000
    verts, norms, uvs, faces = [], [], [], []
    base = 0
    for sheet, opens in zip(damage.sheets, opened, strict=True):
        spall = sheet.masks.spall[::-1]  # row = v texel
        if opens is None:
            continue
        depth = sheet.masks.spall_depth_mm[::-1]
        chart = charts[sheet.chart]
        h, w = spall.shape
        ny, nx = -(-h // step), -(-w // step)
        pad = np.zeros((ny * step, nx * step), bool)
        pad[:h, :w] = opens
        cells = pad.reshape(ny, step, nx, step).any(axis=(1, 3))
        rim = sheet.masks.spall_rim
        corner = _corner_depths(depth, spall, None if rim is None else rim[::-1], step)
        rows = np.minimum(np.arange(ny + 1) * step, h)
        cols = np.minimum(np.arange(nx + 1) * step, w)
        sunk = np.maximum(corner[np.ix_(rows, cols)], floor_mm) / 1000
        used = np.zeros((ny + 1, nx + 1), bool)
        for dj in (0, 1):
            for di in (0, 1):
                used[dj : dj + ny, di : di + nx] |= cells
        index = np.full(used.shape, -1, np.int64)
        index[used] = np.arange(int(used.sum()))
        jj, ii = np.nonzero(used)
        a, b = cols[ii] * t, rows[jj] * t
        o, u, v = (np.asarray(x, np.float64) for x in (chart.origin, chart.u, chart.v))
        n = np.cross(u, v)
        pos = o + a[:, None] * u + b[:, None] * v - sunk[jj, ii][:, None] * n
        uv = (np.asarray(chart.offset, np.float64) + np.stack([a, b], -1) / t) / atlas
        cj, ci = np.nonzero(cells)
        c00, c10 = index[cj, ci], index[cj, ci + 1]
        c11, c01 = index[cj + 1, ci + 1], index[cj + 1, ci]
        quads = np.stack([c00, c10, c11, c00, c11, c01], -1).reshape(-1, 3)  # CCW about n
        verts.append(pos)
        norms.append(np.tile(n, (len(pos), 1)))
        uvs.append(uv)
        faces.append(quads + base)
        base += len(pos)
    if not verts:
        return None
    return (
        np.concatenate(verts).astype(np.float32),
        np.concatenate(norms).astype(np.float32),
        np.concatenate(uvs).astype(np.float32),
        np.concatenate(faces).astype(np.uint32),
    )


def _runs(mask: np.ndarray, gap: int = 2) -> list[tuple[int, int]]:
    """(first, last) indices of the runs of True in a 1D mask, bridging gaps <= gap."""
    idx = np.nonzero(mask)[0]
    if not len(idx):
        return []
    cut = np.nonzero(np.diff(idx) > gap + 1)[0]
    starts = np.r_[idx[0], idx[cut + 1]]
    ends = np.r_[idx[cut], idx[-1]]
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def rebar_geometry(building, comp: Component, damage: ComponentDamage, sides: int = 8):
    """(vertices, normals, faces) of the exposed bars and ties of a member as cylinders
    at the bar layout's positions and diameters, over the stretches where its rebar
    mask shows them; None when no steel is exposed."""
    if not any(s.masks.rebar.any() for s in damage.sheets):
        return None
    section = member_section(building, comp)
    charts = {c.name: c for c in comp.charts}
    t_m = comp.texel_mm / 1000
    parts = []
    for sheet in damage.sheets:
        rebar = sheet.masks.rebar
        if not rebar.any():
            continue
        frame = face_frame(section, charts[sheet.chart], rebar.shape, t_m)
        if frame is None:
            continue
        # (lateral, axial) per texel as 2D grids
        lat = frame.lateral[None, :] if frame.lateral_cols else frame.lateral[:, None]
        ax = frame.t[:, None] if frame.lateral_cols else frame.t[None, :]
        lat, ax = np.broadcast_to(lat, rebar.shape), np.broadcast_to(ax, rebar.shape)
        inward = -frame.sign * frame.e_face
        face_point = section.corner + frame.face * frame.e_face
        bars = frame.visible_bars(section)
        for p1p2d in bars:
            r, q = p1p2d[2] / 2, p1p2d[1 - frame.own]
            on = rebar & (np.abs(lat - q) <= max(r, t_m / 2))
            if not on.any():
                continue
            along = np.zeros(len(frame.t), bool)
            hit_t = ax[on]
            order = np.sort(frame.t)
            along[np.searchsorted(order, hit_t).clip(0, len(order) - 1)] = True
            for i0, i1 in _runs(along):
                t0, t1 = max(order[i0] - r, 0.0), min(order[i1] + r, section.length)
                centre = face_point + inward * section.cover + q * frame.e_lat
                parts.append(
                    cylinder(centre + t0 * section.axis, centre + t1 * section.axis, r, sides)
                )
        if not bars:
            continue
        d_b = max(b[2] for b in bars)
        d_t, s = section.tie_diameter, section.tie_spacing
        lo = min(b[1 - frame.own] - b[2] / 2 for b in bars) - d_t
        hi = max(b[1 - frame.own] + b[2] / 2 for b in bars) + d_t
        centres = s / 2 + s * np.arange(int(section.length // s) + 1)
        depth = section.cover - d_b / 2 - d_t / 2  # the tie's centre line
        lats = np.sort(frame.lateral)
        for tc in centres[centres <= section.length]:
            on = rebar & (np.abs(ax - tc) <= max(d_t / 2, t_m / 2)) & (lat >= lo) & (lat <= hi)
            if not on.any():
                continue
            across = np.zeros(len(lats), bool)
            across[np.searchsorted(lats, lat[on]).clip(0, len(lats) - 1)] = True
            for i0, i1 in _runs(across):
                # within the hoop, and within the face (a beam's hoop runs on into the slab)
                l0 = max(lats[i0] - d_t, lo, lats[0] - t_m / 2)
                l1 = min(lats[i1] + d_t, hi, lats[-1] + t_m / 2)
                centre = face_point + inward * depth + tc * section.axis
                parts.append(
                    cylinder(centre + l0 * frame.e_lat, centre + l1 * frame.e_lat, d_t / 2, sides)
                )
    if not parts:
        return None
    verts, norms, faces, base = [], [], [], 0
    for v, n, f in parts:
        verts.append(v)
        norms.append(n)
        faces.append(f + base)
        base += len(v)
    return (
        np.concatenate(verts).astype(np.float32),
        np.concatenate(norms).astype(np.float32),
        np.concatenate(faces).astype(np.uint32),
    )

"""Spalls as real depressions: a relief mesh behind each spalled face.

A damaged component's face mesh is drawn with its spall (and rebar) texels cut out
(``SceneMesh.cut``: every pass discards them by the same nearest-texel test), and the
relief mesh fills the hole from behind: a grid over the spalled texels of each sheet,
``step`` texels a cell, every cell holding a spalled texel kept, each corner sunk along
the face's inward normal by the mean spall depth of the texels around it (at least
``floor_mm``, so that beside the hole the face always wins the depth test). It carries
the component's own UVs, material and labels, so its colour, normal map and damage
label are the texture's; only the geometry changes, and it changes the depth pass too:
a spall reads as a hole at grazing angles and its depth is that of its floor.
"""

from __future__ import annotations

import numpy as np

from rastergen.damage.building import ComponentDamage
from rastergen.geometry import Component


def spall_relief(
    comp: Component, damage: ComponentDamage, step: int = 3, floor_mm: float = 2.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(vertices (V, 3) float32, normals (V, 3) float32, uvs (V, 2) float32, faces (F, 3)
    uint32) of the relief behind ``comp``'s spalls, or None without spalls."""
    charts = {c.name: c for c in comp.charts}
    atlas = np.asarray(comp.atlas_size, np.float64)
    t = comp.texel_mm / 1000
    verts, norms, uvs, faces = [], [], [], []
    base = 0
    for sheet in damage.sheets:
        spall = sheet.masks.spall[::-1]  # row = v texel
        if not spall.any():
            continue
        depth = sheet.masks.spall_depth_mm[::-1]
        chart = charts[sheet.chart]
        h, w = spall.shape
        ny, nx = -(-h // step), -(-w // step)
        pad = np.zeros((ny * step, nx * step), bool)
        pad[:h, :w] = spall
        cells = pad.reshape(ny, step, nx, step).any(axis=(1, 3))
        # corner depths: the mean over the (up to 4) texels that share the corner
        d = np.zeros((h + 2, w + 2), np.float32)
        d[1:-1, 1:-1] = depth
        corner = (d[:-1, :-1] + d[1:, :-1] + d[:-1, 1:] + d[1:, 1:]) / 4  # (h + 1, w + 1)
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

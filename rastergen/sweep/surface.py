"""The inspected building as surface samples: what a sweep counts coverage and damage on.

Every mesh of the building (``scene_class`` building, instance id >= 1) is sampled on a
lattice in its own UV atlas, the component's panel frame, so every surface point is
counted once, whatever the number of views that see it: lattice steps of ``spacing_m``
along u and v (each axis scaled by the mesh's mean metres per UV unit along it), one
sample at each lattice point inside a triangle, plus the centroid of any triangle no
lattice point falls in. A sample's ``area`` is its triangle's world area shared by the
triangle's samples, so the areas of a mesh's samples add up to the mesh's area exactly.
Position and normal are interpolated from the triangle's vertices.

A sample's damage is what the label pass would give at that surface point: the damage
map's id at its texel; on a mesh with ``cut`` a spall or rebar texel is a hole (no
sample: the spall's relief mesh behind it has its own), on a relief (``inside_spall``)
every sample is spall unless rebar. Facades are told by the sample's normal:
``south``/``east``/``north``/``west`` (the horizontal direction it faces), ``top``
(n_z > 0.5) and ``bottom`` (n_z < -0.5).

Cracks are sampled on their centre lines (``CrackMap``): every texel whose stored vector
to the centre line is at most half a texel long gives one sample at the foot of that
vector, so a crack of length L has about L / texel samples whatever its direction
(a band one texel wide holds one texel centre per texel of length on average); each
carries the crack's local width in mm (``2 half_width`` texels times the width factor
stored at the foot, at the mesh's texel size), its
component's damage state and one texel of length. Cracks under a spall's hole and where
the damage map holds another damage id are not samples (the label pass shows the spall
there).

``exterior`` marks the inspectable surface; ``rastergen.sweep.score.mark_exterior`` sets
it by rendering the building alone from far around it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from rastergen.core.scene import SceneMesh
from rastergen.labels import COMPONENT_CLASS, DAMAGE, SceneClass
from rastergen.materials.cracks import decode, decode_width

FACADES = ("south", "east", "north", "west", "top", "bottom")
NONE, CRACK, SPALL, REBAR = (DAMAGE.by_name(n).id for n in ("none", "crack", "spall", "rebar"))
_HORIZONTAL = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])


@dataclass(frozen=True)
class Surface:
    """Samples of the building's surface (module docstring); arrays share their length.

    ``components`` maps instance id -> (name, component class id, damage_state label
    id), for every sampled component."""

    points: np.ndarray  # (N, 3) float64 world
    normals: np.ndarray  # (N, 3) float64 unit
    area: np.ndarray  # (N,) float64 m^2
    instance: np.ndarray  # (N,) int32
    cls: np.ndarray  # (N,) uint8 component_class id
    facade: np.ndarray  # (N,) uint8 index into FACADES
    damage: np.ndarray  # (N,) uint8 DAMAGE id
    state: np.ndarray  # (N,) uint8 damage_state label id (DS + 1)
    crack_points: np.ndarray  # (M, 3)
    crack_normals: np.ndarray  # (M, 3)
    crack_width_mm: np.ndarray  # (M,) float64
    crack_length_m: np.ndarray  # (M,) float64
    crack_instance: np.ndarray  # (M,) int32
    crack_state: np.ndarray  # (M,) uint8 damage_state label id
    components: dict[int, tuple[str, int, int]] = field(default_factory=dict)
    relief: np.ndarray | None = None  # (N,) bool: on a spall's relief mesh
    exterior: np.ndarray | None = None  # (N,) bool; None: not marked yet
    crack_exterior: np.ndarray | None = None  # (M,) bool

    def __len__(self) -> int:
        return len(self.area)

    def subset(self, keep: np.ndarray, crack_keep: np.ndarray) -> Surface:
        """The samples where ``keep`` (and crack samples where ``crack_keep``)."""
        upd: dict[str, Any] = {}
        for name in ARRAY_FIELDS:
            v = getattr(self, name)
            upd[name] = None if v is None else v[crack_keep if name.startswith("crack_") else keep]
        return replace(self, **upd)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array that is set, by field name (for ``np.savez``)."""
        return {n: getattr(self, n) for n in ARRAY_FIELDS if getattr(self, n) is not None}


#: the per-sample array fields of ``Surface`` (crack samples: the ``crack_`` ones)
ARRAY_FIELDS = tuple(f.name for f in fields(Surface) if f.name != "components")


def facade_of(normals: np.ndarray) -> np.ndarray:
    """(N,) uint8 FACADES index of unit normals (N, 3)."""
    out = np.argmax(normals[:, :2] @ _HORIZONTAL.T, axis=1).astype(np.uint8)
    out[normals[:, 2] > 0.5] = FACADES.index("top")
    out[normals[:, 2] < -0.5] = FACADES.index("bottom")
    return out


def _scales(mesh: SceneMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Per triangle: world area (F,), UV corners (F, 3, 2), world corners (F, 3, 3); and the
    mesh's area-weighted mean metres per UV unit along u and along v."""
    f = mesh.faces.astype(np.int64)
    P = mesh.vertices.astype(np.float64)[f]
    T = mesh.uvs.astype(np.float64)[f]
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    t1, t2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    det = t1[:, 0] * t2[:, 1] - t1[:, 1] * t2[:, 0]
    ok = np.abs(det) > 1e-14
    safe = np.where(ok, det, 1.0)[:, None]
    dPdu = (e1 * t2[:, 1:2] - e2 * t1[:, 1:2]) / safe  # world metres per unit u
    dPdv = (e2 * t1[:, 0:1] - e1 * t2[:, 0:1]) / safe
    w = np.where(ok, area, 0.0)
    if w.sum() <= 0:
        return area, T, P, 1.0, 1.0
    su = float((np.linalg.norm(dPdu, axis=1) * w).sum() / w.sum())
    sv = float((np.linalg.norm(dPdv, axis=1) * w).sum() / w.sum())
    return area, T, P, max(su, 1e-9), max(sv, 1e-9)


def _barycentric(T: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(K, 3) barycentric coordinates of points q (K, 2) in UV triangles T (K, 3, 2)."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    v0, v1, v2 = b - a, c - a, q - a
    d = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    d = np.where(np.abs(d) > 1e-18, d, np.inf)
    l1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / d
    l2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / d
    return np.stack([1 - l1 - l2, l1, l2], axis=1)


def _lattice(T: np.ndarray, du: float, dv: float) -> tuple[np.ndarray, np.ndarray]:
    """Lattice points ((i + 1/2) du, (j + 1/2) dv) inside each UV triangle: (triangle
    index (K,), barycentric (K, 3)), in triangle order then row-major."""
    lo, hi = T.min(axis=1), T.max(axis=1)
    i0 = np.ceil(lo[:, 0] / du - 0.5).astype(np.int64)
    i1 = np.floor(hi[:, 0] / du - 0.5).astype(np.int64)
    j0 = np.ceil(lo[:, 1] / dv - 0.5).astype(np.int64)
    j1 = np.floor(hi[:, 1] / dv - 0.5).astype(np.int64)
    nx, ny = np.maximum(i1 - i0 + 1, 0), np.maximum(j1 - j0 + 1, 0)
    n = nx * ny
    tri = np.repeat(np.arange(len(T)), n)
    if not len(tri):
        return tri, np.zeros((0, 3))
    k = np.arange(len(tri)) - np.repeat(np.cumsum(n) - n, n)
    ii = i0[tri] + k % nx[tri]
    jj = j0[tri] + k // nx[tri]
    q = np.column_stack([(ii + 0.5) * du, (jj + 0.5) * dv])
    bary = _barycentric(T[tri], q)
    inside = (bary >= -1e-12).all(axis=1)
    return tri[inside], bary[inside]


def _interp(mesh: SceneMesh, tri: np.ndarray, bary: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = mesh.faces.astype(np.int64)[tri]
    P = mesh.vertices.astype(np.float64)[f]
    N = mesh.normals.astype(np.float64)[f]
    p = np.einsum("kj,kjd->kd", bary, P)
    n = np.einsum("kj,kjd->kd", bary, N)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return p, n / np.where(length > 0, length, 1.0)


def _texels(shape: tuple[int, ...], uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of the image texel (row 0 at v = 1) under each uv (K, 2)."""
    h, w = shape[:2]
    col = np.clip(np.floor(uv[:, 0] * w).astype(np.int64), 0, w - 1)
    row = np.clip(np.floor((1.0 - uv[:, 1]) * h).astype(np.int64), 0, h - 1)
    return row, col


def _damage_at(mesh: SceneMesh, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(damage id (K,), keep (K,) False for the holes of a cut mesh) at uv."""
    dmg = np.full(len(uv), NONE, np.uint8)
    if mesh.damage_map is not None:
        dmg = mesh.damage_map[_texels(mesh.damage_map.shape, uv)]
    keep = np.ones(len(uv), bool)
    if mesh.cut:
        keep = (dmg != SPALL) & (dmg != REBAR)
    if mesh.inside_spall:
        dmg = np.where(dmg == REBAR, REBAR, SPALL).astype(np.uint8)
    return dmg, keep


def _mesh_samples(mesh: SceneMesh, spacing: float) -> dict[str, np.ndarray]:
    area, T, _, su, sv = _scales(mesh)
    tri, bary = _lattice(T, spacing / su, spacing / sv)
    counts = np.bincount(tri, minlength=len(area))
    lonely = np.nonzero((counts == 0) & (area > 0))[0]  # slivers: their centroid
    tri = np.concatenate([tri, lonely])
    bary = np.concatenate([bary, np.full((len(lonely), 3), 1 / 3)])
    counts[lonely] = 1
    p, n = _interp(mesh, tri, bary)
    uv = np.einsum("kj,kjd->kd", bary, T[tri])
    dmg, keep = _damage_at(mesh, uv)
    return {
        "points": p[keep],
        "normals": n[keep],
        "area": (area[tri] / counts[tri])[keep],
        "damage": dmg[keep],
    }


def _locate(T: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(triangle (K,), barycentric (K, 3)) of each uv point q (K, 2) in a mesh's UV
    triangles T (F, 3, 2); triangle -1 where none holds it."""
    tri = np.full(len(q), -1, np.int64)
    bary = np.zeros((len(q), 3))
    lo, hi = T.min(axis=1), T.max(axis=1)
    for start in range(0, len(q), 4096):
        qs = q[start : start + 4096]
        near = ((qs[:, None] >= lo[None] - 1e-9) & (qs[:, None] <= hi[None] + 1e-9)).all(-1)
        pi, fi = np.nonzero(near)
        b = _barycentric(T[fi], qs[pi])
        ok = (b >= -1e-9).all(axis=1)
        pi, fi, b = pi[ok], fi[ok], b[ok]
        first = np.unique(pi, return_index=True)[1]  # lowest triangle index per point
        tri[start + pi[first]] = fi[first]
        bary[start + pi[first]] = b[first]
    return tri, bary


def _crack_samples(mesh: SceneMesh) -> dict[str, np.ndarray] | None:
    cmap = mesh.crack_map
    if cmap is None or cmap.half_width <= 0:
        return None
    stored = cmap.offsets[::-1]  # row = v texel
    h, w = stored.shape[:2]
    o = decode(stored, cmap.range)
    on_line = np.linalg.norm(o, axis=-1) <= 0.5
    y, x = np.nonzero(on_line)
    if not len(y):
        return None
    uv = np.column_stack([(x + 0.5 + o[y, x, 0]) / w, (y + 0.5 + o[y, x, 1]) / h])
    area, T, _, _, _ = _scales(mesh)
    tri, bary = _locate(T, uv)
    dmg, keep = _damage_at(mesh, uv)
    keep &= (tri >= 0) & (dmg == NONE)
    if not keep.any():
        return None
    p, n = _interp(mesh, tri[keep], bary[keep])
    texel_m = float(np.sqrt(area.sum() / max(_uv_area(T), 1e-18) / (w * h)))
    k = int(keep.sum())
    return {
        "points": p,
        "normals": n,
        # the local width: the sampled one times the stored factor at the foot
        "width_mm": 2 * cmap.half_width * decode_width(stored[y, x][keep]) * texel_m * 1000.0,
        "length_m": np.full(k, texel_m),
    }


def _uv_area(T: np.ndarray) -> float:
    t1, t2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    return float(0.5 * np.abs(t1[:, 0] * t2[:, 1] - t1[:, 1] * t2[:, 0]).sum())


def building_meshes(meshes) -> list[SceneMesh]:
    """The meshes of the inspected building's components."""
    return [m for m in meshes if m.scene_class == SceneClass.BUILDING and m.instance_id > 0]


def sample_surface(meshes, spacing_m: float = 0.05) -> Surface:
    """The building's surface samples (module docstring) from a scene's meshes."""
    if not spacing_m > 0:
        raise ValueError(f"spacing_m: {spacing_m}; allowed: > 0")
    parts: dict[str, list[np.ndarray]] = {}
    cracks: dict[str, list[np.ndarray]] = {}
    components: dict[int, tuple[str, int, int]] = {}
    for mesh in building_meshes(meshes):
        name = mesh.name.removesuffix("/relief")
        if mesh.instance_id not in components or not mesh.inside_spall:
            components[mesh.instance_id] = (name, mesh.component_class, mesh.damage_state)
        s = _mesh_samples(mesh, spacing_m)
        k = len(s["area"])
        s |= {
            "instance": np.full(k, mesh.instance_id, np.int32),
            "cls": np.full(k, mesh.component_class, np.uint8),
            "state": np.full(k, mesh.damage_state, np.uint8),
            "relief": np.full(k, mesh.inside_spall, bool),
        }
        for key, v in s.items():
            parts.setdefault(key, []).append(v)
        c = _crack_samples(mesh)
        if c is not None:
            m = len(c["width_mm"])
            c |= {
                "instance": np.full(m, mesh.instance_id, np.int32),
                "state": np.full(m, mesh.damage_state, np.uint8),
            }
            for key, v in c.items():
                cracks.setdefault(key, []).append(v)
    if not parts:
        raise ValueError("the scene has no building component to sample")

    def cat(d: dict[str, list[np.ndarray]], key: str, shape: tuple[int, ...], dtype) -> np.ndarray:
        return np.concatenate(d[key]) if key in d else np.zeros(shape, dtype)

    normals = cat(parts, "normals", (0, 3), np.float64)
    return Surface(
        points=cat(parts, "points", (0, 3), np.float64),
        normals=normals,
        area=cat(parts, "area", (0,), np.float64),
        instance=cat(parts, "instance", (0,), np.int32),
        cls=cat(parts, "cls", (0,), np.uint8),
        facade=facade_of(normals),
        damage=cat(parts, "damage", (0,), np.uint8),
        state=cat(parts, "state", (0,), np.uint8),
        crack_points=cat(cracks, "points", (0, 3), np.float64),
        crack_normals=cat(cracks, "normals", (0, 3), np.float64),
        crack_width_mm=cat(cracks, "width_mm", (0,), np.float64),
        crack_length_m=cat(cracks, "length_m", (0,), np.float64),
        crack_instance=cat(cracks, "instance", (0,), np.int32),
        crack_state=cat(cracks, "state", (0,), np.uint8),
        components=components,
        relief=cat(parts, "relief", (0,), bool),
    )


def class_name(cls: int) -> str:
    return COMPONENT_CLASS.labels[cls].name

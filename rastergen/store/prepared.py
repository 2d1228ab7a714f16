"""A prepared scene: everything a renderer needs for one building in its context, as
arrays and JSON that ``rastergen.store.container`` writes in one file.

``PreparedScene`` holds the scene meshes (geometry, ids, materials, damage and crack
maps, spall reliefs and rebar), the raster backend's ``UploadPlan`` (the texture pages
with their mip chains, the vertex and index buffers, the draw groups) and the
building's record (spec, seed, ground motion, structural response, damage table).

The texture maps are stored once: in the plan's textures. On reading, each mesh's
maps are rebuilt from the rectangle its maps went to (``UploadPlan.sources``), as
views where the layout allows (base colour, damage labels, crack offsets) and from
the channels the upload layout drops (a normal map's z, a metallic-roughness map's
red), which are stored beside them. The rebuilt meshes are equal, array for array,
to the ones that were prepared, and share maps where those did (a face and its
relief one material and damage map), so ``plan_upload`` of them gives the stored plan
again (``tests/store``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from rastergen.core.scene import CrackMap, Lod, Material, SceneMesh
from rastergen.render.upload import (
    DrawGroup,
    LodTable,
    MapRect,
    MapSources,
    TextureData,
    UploadPlan,
    damage_of_alpha,
)

_GEOMETRY = ("vertices", "normals", "uvs", "faces")
_FLAGS = (
    "component_class",
    "instance_id",
    "damage_state",
    "cut",
    "inside_spall",
    "casts_shadow",
    "scene_class",
)


@dataclass(frozen=True, eq=False)
class PreparedScene:
    meshes: tuple[SceneMesh, ...]
    plan: UploadPlan
    record: dict[str, Any]


class _Arrays:
    """Arrays of an entry as they are added (index in the entry's array table)."""

    def __init__(self) -> None:
        self.items: list[np.ndarray] = []

    def add(self, a: np.ndarray) -> int:
        self.items.append(a)
        return len(self.items) - 1


def _rect(r: MapRect | None) -> list[int] | None:
    return None if r is None else [r.texture, r.x, r.y, r.width, r.height]


def _unrect(v: list[int] | None) -> MapRect | None:
    return None if v is None else MapRect(*v)


def encode(p: PreparedScene) -> tuple[dict[str, Any], list[np.ndarray]]:
    """The JSON meta and the arrays of ``p`` for ``container.write``."""
    arrays = _Arrays()
    plan = p.plan
    textures = [
        {"kind": t.kind, "levels": [arrays.add(a) for a in t.levels]} for t in plan.textures
    ]
    meta_plan = {
        "vertices": arrays.add(plan.vertices),
        "indices": arrays.add(plan.indices),
        "textures": textures,
        "groups": [{f.name: getattr(g, f.name) for f in fields(DrawGroup)} for g in plan.groups],
        "sources": [[_rect(s.base), _rect(s.surface), _rect(s.crack)] for s in plan.sources],
        "bounds": plan.bounds.tolist(),
        "caster_bounds": None if plan.caster_bounds is None else plan.caster_bounds.tolist(),
        "caster_dtype": None if plan.caster_bounds is None else plan.caster_bounds.dtype.str,
        "page_limit": plan.page_limit,
        "ground_ao": plan.ground_ao,
        "ground_rect": None if plan.ground_rect is None else list(plan.ground_rect),
        "lods": None
        if plan.lods is None
        else {f.name: arrays.add(getattr(plan.lods, f.name)) for f in fields(LodTable)},
    }
    # materials, damage maps and crack maps once each, in the order the meshes show them
    materials: dict[int, int] = {}
    damage: dict[int, int] = {}
    cracks: dict[int, int] = {}
    meta_materials: list[dict[str, Any]] = []
    meta_damage: list[dict[str, Any]] = []
    meta_cracks: list[dict[str, Any]] = []
    meshes: list[dict[str, Any]] = []
    geometry: dict[str, list[np.ndarray]] = {name: [] for name in _GEOMETRY}
    for m, src in zip(p.meshes, plan.sources, strict=True):
        mat = m.material
        if id(mat) not in materials:
            materials[id(mat)] = len(meta_materials)
            meta_materials.append(_encode_material(mat, src, arrays))
        if m.damage_map is not None and id(m.damage_map) not in damage:
            damage[id(m.damage_map)] = len(meta_damage)
            meta_damage.append(
                {
                    "from": _rect(src.base),
                    "shape": list(m.damage_map.shape),
                    "spall_field": m.spall_field is not None,  # in the same alpha
                }
            )
        if m.crack_map is not None and id(m.crack_map) not in cracks:
            cracks[id(m.crack_map)] = len(meta_cracks)
            c = m.crack_map
            meta_cracks.append(
                {
                    "from": _rect(src.crack),
                    "half_width": float(c.half_width),
                    "range": float(c.range),
                }
            )
        for name in _GEOMETRY:
            geometry[name].append(getattr(m, name))
        meshes.append(
            {
                "name": m.name,
                "material": materials[id(mat)],
                "damage_map": None if m.damage_map is None else damage[id(m.damage_map)],
                "crack_map": None if m.crack_map is None else cracks[id(m.crack_map)],
                "counts": [len(m.vertices), len(m.faces)],
                "coarser": [
                    {
                        "below": float(lod.below_px_per_m),
                        **{name: arrays.add(getattr(lod, name)) for name in _GEOMETRY},
                    }
                    for lod in m.coarser
                ],
                **{f: _plain(getattr(m, f)) for f in _FLAGS},
            }
        )
    meta_geometry = {}
    for name, parts in geometry.items():
        dtype = parts[0].dtype if parts else np.float32
        if any(a.dtype != dtype for a in parts):
            raise TypeError(f"mesh {name} arrays of mixed dtypes")
        meta_geometry[name] = arrays.add(np.concatenate(parts) if parts else np.zeros(0, dtype))
    meta = {
        "plan": meta_plan,
        "materials": meta_materials,
        "damage_maps": meta_damage,
        "crack_maps": meta_cracks,
        "meshes": meshes,
        "geometry": meta_geometry,
        "record": p.record,
    }
    return meta, arrays.items


def _plain(v: Any) -> Any:
    """A numpy scalar as the Python value JSON takes."""
    return v.item() if isinstance(v, np.generic) else v


def _encode_material(mat: Material, src: MapSources, arrays: _Arrays) -> dict[str, Any]:
    """A material's factors and how to rebuild its maps from the plan: the channels the
    upload layout keeps come from ``src``'s rectangles, the others are stored here."""
    out: dict[str, Any] = {
        "name": mat.name,
        "base_color": [float(c) for c in mat.base_color],
        "roughness": float(mat.roughness),
        "metallic": float(mat.metallic),
    }
    base, normal, mr = mat.base_color_map, mat.normal_map, mat.metallic_roughness_map
    if base is not None:
        out["base"] = {"from": _rect(src.base), "channels": base.shape[2]}
        if base.shape[2] == 4:
            out["base"]["alpha"] = arrays.add(base[..., 3])
    if normal is not None:
        out["normal"] = {"from": _rect(src.surface), "z": arrays.add(normal[..., 2])}
    if mr is not None:
        if normal is not None and normal.shape[:2] != mr.shape[:2]:
            out["mr"] = {"whole": arrays.add(mr)}  # resized in the surface map: kept whole
        else:
            out["mr"] = {"from": _rect(src.surface), "r": arrays.add(mr[..., 0])}
    return out


def _image(view: np.ndarray) -> np.ndarray:
    """A map in image orientation (row 0 at the top) from its GL-oriented rectangle."""
    return view[::-1]


def decode(meta: dict[str, Any], arrays: list[np.ndarray]) -> PreparedScene:
    """The ``PreparedScene`` of an entry (``encode``'s inverse)."""
    mp = meta["plan"]
    textures = tuple(
        TextureData(t["kind"], tuple(arrays[i] for i in t["levels"])) for t in mp["textures"]
    )
    caster = mp["caster_bounds"]
    plan = UploadPlan(
        arrays[mp["vertices"]],
        arrays[mp["indices"]],
        textures,
        tuple(DrawGroup(**{**g, "base_color": tuple(g["base_color"])}) for g in mp["groups"]),
        tuple(MapSources(*(_unrect(r) for r in s)) for s in mp["sources"]),
        np.asarray(mp["bounds"], np.float64),
        None if caster is None else np.asarray(caster, np.dtype(mp["caster_dtype"])),
        mp["page_limit"],
        mp.get("ground_ao"),
        None if mp.get("ground_rect") is None else tuple(mp["ground_rect"]),
        None
        if mp.get("lods") is None
        else LodTable(**{k: arrays[i] for k, i in mp["lods"].items()}),
    )

    def view(rect: list[int]) -> np.ndarray:
        r = _unrect(rect)
        assert r is not None
        return _image(r.view(plan))

    materials = [_decode_material(m, arrays, view) for m in meta["materials"]]
    damage, fields = [], []
    for d in meta["damage_maps"]:
        ids, field = damage_of_alpha(view(d["from"])[..., 3])
        damage.append(ids)
        fields.append(field if d["spall_field"] else None)
    cracks = [
        CrackMap(view(c["from"]), float(c["half_width"]), float(c["range"]))
        for c in meta["crack_maps"]
    ]
    geometry = {name: arrays[i] for name, i in meta["geometry"].items()}
    meshes, v0, f0 = [], 0, 0
    for m in meta["meshes"]:
        nv, nf = m["counts"]
        meshes.append(
            SceneMesh(
                m["name"],
                geometry["vertices"][v0 : v0 + nv],
                geometry["normals"][v0 : v0 + nv],
                geometry["uvs"][v0 : v0 + nv],
                geometry["faces"][f0 : f0 + nf],
                materials[m["material"]],
                damage_map=None if m["damage_map"] is None else damage[m["damage_map"]],
                crack_map=None if m["crack_map"] is None else cracks[m["crack_map"]],
                spall_field=None if m["damage_map"] is None else fields[m["damage_map"]],
                coarser=tuple(
                    Lod(c["below"], *(arrays[c[name]] for name in _GEOMETRY))
                    for c in m.get("coarser", ())
                ),
                **{f: m[f] for f in _FLAGS},
            )
        )
        v0, f0 = v0 + nv, f0 + nf
    return PreparedScene(tuple(meshes), plan, meta["record"])


def _stack(*parts: np.ndarray) -> np.ndarray:
    """(H, W, C) uint8 of channel blocks (H, W, c) or (H, W), one copy."""
    blocks = [p[..., None] if p.ndim == 2 else p for p in parts]
    out = np.zeros((*blocks[0].shape[:2], sum(b.shape[2] for b in blocks)), np.uint8)
    c = 0
    for b in blocks:
        out[..., c : c + b.shape[2]] = b
        c += b.shape[2]
    return out


@dataclass(frozen=True, eq=False)
class _StoredMaterial(Material):
    """A ``Material`` whose normal and metallic-roughness maps are stacked on first use:
    they need a copy (they get back the channel the upload layout drops), and the
    raster backend, drawing from the stored plan, never reads them."""

    _pending: dict[str, Callable[[], np.ndarray]] = field(
        default_factory=dict, repr=False, compare=False
    )

    def __getattribute__(self, name: str) -> Any:
        if name in _LAZY:
            pending = object.__getattribute__(self, "_pending")
            if pending:
                with _STACKING:  # one thread stacks a map; the others wait for it
                    make = pending.pop(name, None)
                    if make is not None:
                        object.__setattr__(self, name, make())
        return object.__getattribute__(self, name)


_LAZY = frozenset({"normal_map", "metallic_roughness_map"})
_STACKING = threading.Lock()


def _decode_material(m: dict[str, Any], arrays: list[np.ndarray], view: Any) -> Material:
    maps: dict[str, np.ndarray] = {}
    pending: dict[str, Callable[[], np.ndarray]] = {}
    if "base" in m:
        rgba = view(m["base"]["from"])
        if m["base"]["channels"] == 4:
            maps["base_color_map"] = _stack(rgba[..., :3], arrays[m["base"]["alpha"]])
        else:
            maps["base_color_map"] = rgba[..., :3]
    if "normal" in m:
        surface, z = view(m["normal"]["from"]), arrays[m["normal"]["z"]]
        pending["normal_map"] = lambda: _stack(surface[..., :2], z)
    if "mr" in m:
        if "whole" in m["mr"]:
            maps["metallic_roughness_map"] = arrays[m["mr"]["whole"]]
        else:
            surf, r = view(m["mr"]["from"]), arrays[m["mr"]["r"]]
            pending["metallic_roughness_map"] = lambda: _stack(r, surf[..., 2:4])
    args = (
        m["name"],
        tuple(m["base_color"]),
        float(m["roughness"]),
        float(m["metallic"]),
    )
    make: Any = Material
    if pending:  # an empty stand-in until first use (``None`` would read as "no map")
        make = _StoredMaterial
        maps.update({k: _UNSET for k in pending})
    material: Material = make(*args, **maps, **({"_pending": pending} if pending else {}))
    return material


_UNSET = np.zeros((0, 0, 3), np.uint8)

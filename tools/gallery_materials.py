"""Gallery of the procedural materials and the damage they show, for the README.

Writes into ``--out`` (default ``out/gallery``):

* ``materials.png``: 1 m x 1 m swatches of every layer (brick masonry, plaster, paint
  with dirt, concrete, painted concrete, fracture surfaces of brick and concrete,
  rusted steel), shaded flat from their base colour and normal map;
* ``damage_states.png``: per damage state present, a close-up of a wall and of a
  frame member in that state: the rendered image beside its damage labels;
* ``views.png``: the whole damaged building from afar and a close-up at 2 m.

    python tools/gallery_materials.py [--config configs/default.yaml] [--out out/gallery]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rastergen import pipeline
from rastergen.cameras import camera_from_sensor, look_at
from rastergen.core.colour import linear_to_srgb8
from rastergen.labels import DAMAGE, ComponentClass
from rastergen.materials import textures as tx
from rastergen.materials.compose import building_look, normals_from_height
from rastergen.render import RasterRenderer
from rastergen.scene import building_scene

C = ComponentClass
LIGHT = np.array([-0.4, 0.5, 0.77])


def _caption(img: np.ndarray, text: str) -> np.ndarray:
    out = cv2.copyMakeBorder(img, 22, 0, 0, 0, cv2.BORDER_CONSTANT, value=(255, 255, 255))
    cv2.putText(out, text, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return out


def _shade(layer: tx.Layer, texel_mm: float) -> np.ndarray:
    n = normals_from_height(layer.height_mm, texel_mm)
    light = np.clip(n @ (LIGHT / np.linalg.norm(LIGHT)), 0, 1)[..., None]
    rgb = linear_to_srgb8(layer.base * (0.35 + 0.65 * light))[::-1]
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)


def swatches(building, seeds, size_px: int = 250) -> np.ndarray:
    wall = building.of_class(C.WALL)[0]
    s = tx.surface(wall)
    k = next(i for i, c in enumerate(wall.charts) if c.name == wall.panel.chart)
    rows, cols = np.nonzero(s.chart == k)
    n = min(size_px, rows.max() - rows.min(), cols.max() - cols.min())
    window = (slice(rows.min(), rows.min() + n), slice(cols.min(), cols.min() + n))
    crop = tx.crop(s, window)
    look = building_look(building, seeds)
    rng = seeds.child("gallery").rng()
    brick = tx.masonry(crop, look.brick, look.mortar, look.brick_mm, look.joint_mm, rng)
    plaster = tx.plaster(crop, look.plaster, rng)
    paint = tx.dirt(crop, tx.paint(crop, plaster, look.paint, rng), rng)
    concrete = tx.concrete(crop, look.concrete, rng)
    painted = tx.paint(crop, concrete, np.array([0.45, 0.47, 0.5], np.float32), rng)
    layers = [
        ("brick masonry", brick),
        ("cement plaster", plaster),
        ("paint, grime near the ground", paint),
        ("cast concrete", concrete),
        ("painted concrete", painted),
        ("fracture: brick", tx.fracture(crop, brick, rng)),
        ("fracture: concrete", tx.fracture(crop, concrete, rng)),
        ("rusted steel", tx.rust(crop, rng)),
    ]
    tiles = [_caption(_shade(layer, crop.texel_mm), name) for name, layer in layers]
    return np.vstack([np.hstack(tiles[:4]), np.hstack(tiles[4:])])


def _overlay(frame) -> np.ndarray:
    rgb = cv2.cvtColor(frame["rgb"], cv2.COLOR_RGB2BGR)
    labels = np.array(DAMAGE.palette(), np.uint8)[frame["damage"]][..., ::-1]
    show = frame["damage"] > 0
    out = rgb.copy()
    out[show] = labels[show]
    return out


def close_up(renderer, scene, comp, distance: float, size=(480, 320), damage=None):
    """A view along the principal face's normal at its centre, or at the middle of its
    damage (spall, else crack) when ``damage`` is given."""
    p = comp.panel
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    centre = o + u * p.width / 2 + v * p.height / 2
    if damage is not None:
        m = damage.masks
        mask = m.spall if m.spall.any() else m.crack
        if mask.any():
            rows, cols = np.nonzero(mask)
            k, t = len(rows) // 2, comp.texel_mm / 1000
            centre = o + u * (cols[k] + 0.5) * t + v * (m.shape[0] - rows[k] - 0.5) * t
    R, t = look_at(centre + np.cross(u, v) * distance, centre)
    return renderer.render(scene, camera_from_sensor("dji_phantom3", *size, R, t))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/default.yaml")
    parser.add_argument("--out", default="out/gallery")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = pipeline.load_config(args.config)
    seeds = config.building_seeds()
    run = pipeline.BuildingRun(config, base_dir=Path(args.config).parent)
    building, damage = run.building, run.damage
    cv2.imwrite(str(out / "materials.png"), swatches(building, seeds))
    scene = building_scene(building, run.meshes)
    comps = {c.name: c for c in building.components}
    rows = []
    with RasterRenderer() as renderer:
        for ds in range(4):
            picks = []
            for cls, dist in (("wall", 3.0), ("column", 1.5)):
                # members of the south frame: their principal face (-y) looks outward
                cands = [
                    d
                    for d in damage
                    if d.cls == cls
                    and d.params.state == ds
                    and (cls == "wall" or comps[d.name].grid[1] == 0)
                ]
                if cands:
                    d = max(cands, key=lambda x: x.share("spall") + x.share("crack"))
                    f = close_up(
                        renderer, scene, comps[d.name], dist, damage=d if cls != "wall" else None
                    )
                    img = np.hstack([cv2.cvtColor(f["rgb"], cv2.COLOR_RGB2BGR), _overlay(f)])
                    picks.append(_caption(img, f"DS{ds} {d.name}: image | labels"))
            if picks:
                rows.append(np.hstack(picks) if len(picks) == 2 else picks[0])
        width = max(r.shape[1] for r in rows)
        rows = [
            cv2.copyMakeBorder(r, 0, 0, 0, width - r.shape[1], cv2.BORDER_CONSTANT) for r in rows
        ]
        cv2.imwrite(str(out / "damage_states.png"), np.vstack(rows))
        lo, hi = building.bounds()
        centre = (lo + hi) / 2
        R, t = look_at(centre + np.array([-24.0, -30.0, 14.0]), centre)
        far = renderer.render(scene, camera_from_sensor("dji_phantom3", 960, 540, R, t))
        worst = max((d for d in damage if d.cls == "wall"), key=lambda d: d.share("spall"))
        near = close_up(renderer, scene, comps[worst.name], 2.0, (960, 540))
    views = np.vstack(
        [
            _caption(cv2.cvtColor(far["rgb"], cv2.COLOR_RGB2BGR), "from afar"),
            _caption(cv2.cvtColor(near["rgb"], cv2.COLOR_RGB2BGR), f"{worst.name} at 2 m"),
        ]
    )
    cv2.imwrite(str(out / "views.png"), views)
    for name in ("materials.png", "damage_states.png", "views.png"):
        print(out / name)


if __name__ == "__main__":
    main()

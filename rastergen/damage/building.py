"""Damage of a building's walls from its structural response (stage ``damage``).

For every infill wall: its in-plane story drift (the x-direction drift of its story
for the south and north facades, the y-direction drift for east and west), a damage
state from the fragility curves, Table 4 parameters, and the masks drawn from its
wall type's FE fields at that drift, all from the wall's own seed stream
(``<root>:building/<i>/damage/<component name>``), so adding a component or a draw
elsewhere never changes another wall's damage. The masks are at the wall's texture
resolution over its panel frame (clear span x clear height at ``texel_mm``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rastergen.damage.fragility import DamageParameters, sample_parameters, sample_state
from rastergen.damage.masks import Masks, component_masks
from rastergen.geometry import Building
from rastergen.labels import ComponentClass
from rastergen.seeding import Seeds
from rastergen.spec.damage import DamageOptions
from rastergen.structure.components import WallType


@dataclass(frozen=True)
class ComponentDamage:
    name: str
    cls: str
    story: int
    drift: float
    params: DamageParameters
    masks: Masks

    def row(self) -> dict:
        p = self.params
        return {
            "component": self.name,
            "class": self.cls,
            "story": self.story,
            "drift": round(self.drift, 7),
            "damage_state": p.state,
            "crack_width_mm": round(p.crack_width_mm, 4),
            "crack_length_ratio": round(p.crack_length_ratio, 4),
            "crack_count": p.crack_count,
            "spall_radius_ratio": round(p.spall_radius_ratio, 5),
            "spall_area_ratio": round(p.spall_area_ratio, 5),
            "exposed_rebar": p.exposed_rebar,
            "crack_share": round(float(self.masks.crack.mean()), 6),
            "spall_share": round(float(self.masks.spall.mean()), 6),
        }


def wall_drift(peak_drift: dict[str, list[float]], facade: str, story: int) -> float:
    direction = "x" if facade in ("south", "north") else "y"
    return float(peak_drift[direction][story - 1])


def damage_walls(
    building: Building,
    peak_drift: dict[str, list[float]],
    wall_types: list[WallType],
    opts: DamageOptions,
    seeds: Seeds,
) -> list[ComponentDamage]:
    """Damage of every wall of ``building`` (see module docstring)."""
    type_of = {w: t for t in wall_types for w in t.walls}
    out = []
    for comp in building.of_class(ComponentClass.WALL):
        wall_type = type_of[comp.name]
        drift = wall_drift(peak_drift, comp.facade, comp.story)
        rng = seeds.child("damage", comp.name).rng()
        state = sample_state(opts.fragility, drift, rng)
        params = sample_parameters(opts, state, rng)
        fields = wall_type.fields.at_drift(drift)
        texel_m = comp.texel_mm / 1000
        shape = (
            max(1, round(comp.panel.height / texel_m)),
            max(1, round(comp.panel.width / texel_m)),
        )
        brick_mm = building.spec.infill.brick.width * 1000
        masks = component_masks(
            *fields,
            params,
            comp.texel_mm,
            shape,
            rng,
            max_depth_mm=min(brick_mm, building.spec.infill.thickness * 500),
            blur_mm=0.2 * wall_type.panel.mesh_m * 1000,  # smooths the FE element blocks
        )
        out.append(ComponentDamage(comp.name, comp.cls.key, comp.story, drift, params, masks))
    return out


def damage_table(damage: list[ComponentDamage]) -> list[dict]:
    return [d.row() for d in damage]


def state_counts(damage: list[ComponentDamage]) -> np.ndarray:
    """(4,) number of components in DS0..DS3."""
    return np.bincount([d.params.state for d in damage], minlength=4)

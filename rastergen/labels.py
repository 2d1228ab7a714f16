"""Every label set of rastergen: ids, names and colours, in one place.

Ids are stable: they are written into every dataset's ``labels.json`` and must
never be renumbered. Id 0 always means "not a building component" (sky, ground,
city context) or "no damage", so an all-zero label image is a valid empty label.

Two component label sets exist:

* ``component_class``: the fine classes the geometry is built from (column,
  beam, slab, wall, window pane, window frame, door, balcony, railing, parapet).
* ``component``: the paper's colour key (Figure 20): wall, column, beam, window,
  frame, balcony. Fine classes map onto it through ``PAPER_COMPONENT_OF``:
  a slab edge reads as part of the beam line, a parapet as wall, a door as an
  opening (window), a railing as part of its balcony.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


@dataclass(frozen=True)
class Label:
    id: int
    name: str
    color: tuple[int, int, int]  # sRGB 0-255, for colourised previews


@dataclass(frozen=True)
class LabelSet:
    name: str
    labels: tuple[Label, ...]
    description: str

    def __post_init__(self) -> None:
        ids = [lab.id for lab in self.labels]
        if ids != list(range(len(ids))):
            raise ValueError(f"label set {self.name}: ids must be 0..n-1 in order, got {ids}")

    def by_name(self, name: str) -> Label:
        for lab in self.labels:
            if lab.name == name:
                return lab
        raise KeyError(f"label set {self.name} has no label {name!r}")

    def palette(self) -> list[tuple[int, int, int]]:
        return [lab.color for lab in self.labels]

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "labels": [{"id": x.id, "name": x.name, "color": list(x.color)} for x in self.labels],
        }


class ComponentClass(IntEnum):
    """Fine component classes of the geometry; values are ``component_class`` label ids."""

    NONE = 0
    COLUMN = 1
    BEAM = 2
    SLAB = 3
    WALL = 4
    WINDOW_PANE = 5
    WINDOW_FRAME = 6
    DOOR = 7
    BALCONY = 8
    RAILING = 9
    PARAPET = 10

    @property
    def key(self) -> str:
        return self.name.lower()


COMPONENT_CLASS = LabelSet(
    "component_class",
    (
        Label(0, "not_a_component", (0, 0, 0)),
        Label(1, "column", (230, 25, 75)),
        Label(2, "beam", (60, 180, 75)),
        Label(3, "slab", (170, 110, 40)),
        Label(4, "wall", (0, 130, 200)),
        Label(5, "window_pane", (70, 240, 240)),
        Label(6, "window_frame", (245, 130, 48)),
        Label(7, "door", (145, 30, 180)),
        Label(8, "balcony", (255, 225, 25)),
        Label(9, "railing", (240, 50, 230)),
        Label(10, "parapet", (128, 128, 0)),
    ),
    "fine component classes of the building geometry",
)

COMPONENT = LabelSet(
    "component",
    (
        Label(0, "not_a_component", (0, 0, 0)),
        Label(1, "wall", (0, 130, 200)),
        Label(2, "column", (230, 25, 75)),
        Label(3, "beam", (60, 180, 75)),
        Label(4, "window", (70, 240, 240)),
        Label(5, "frame", (245, 130, 48)),
        Label(6, "balcony", (255, 225, 25)),
    ),
    "the paper's component key (Figure 20) plus 'not a component'",
)

PAPER_COMPONENT_OF: dict[ComponentClass, str] = {
    ComponentClass.NONE: "not_a_component",
    ComponentClass.COLUMN: "column",
    ComponentClass.BEAM: "beam",
    ComponentClass.SLAB: "beam",
    ComponentClass.WALL: "wall",
    ComponentClass.WINDOW_PANE: "window",
    ComponentClass.WINDOW_FRAME: "frame",
    ComponentClass.DOOR: "window",
    ComponentClass.BALCONY: "balcony",
    ComponentClass.RAILING: "balcony",
    ComponentClass.PARAPET: "wall",
}

DAMAGE_STATE = LabelSet(
    "damage_state",
    (
        Label(0, "not_a_component", (0, 0, 0)),
        Label(1, "ds0", (0, 170, 0)),
        Label(2, "ds1", (255, 220, 0)),
        Label(3, "ds2", (255, 120, 0)),
        Label(4, "ds3", (220, 0, 0)),
    ),
    "component damage state DS0-DS3 (the paper's Figure 20 key); id = DS + 1",
)

DAMAGE = LabelSet(
    "damage",
    (
        Label(0, "none", (0, 0, 0)),
        Label(1, "crack", (255, 255, 255)),
        Label(2, "spall", (0, 160, 255)),
        Label(3, "rebar", (255, 60, 60)),
    ),
    "visible damage class at a pixel: crack, spalling, exposed rebar",
)


class SceneClass(IntEnum):
    """What a pixel shows at the scene level; values are ``scene`` label ids."""

    NONE = 0  # sky, nothing
    BUILDING = 1  # the inspected building (its components carry component labels)
    GROUND = 2
    ROAD = 3
    ROAD_MARKING = 4
    SIDEWALK = 5
    CURB = 6
    NEIGHBOUR = 7  # a neighbouring building (not inspected)
    TREE = 8
    POLE = 9  # light poles, utility poles
    CABLE = 10  # overhead cables
    VEHICLE = 11  # parked cars and other clutter
    FIXTURE = 12  # on the inspected building, not a component: downpipes, brackets, boxes


SCENE = LabelSet(
    "scene",
    (
        Label(0, "none", (0, 0, 0)),
        Label(1, "building", (0, 130, 200)),
        Label(2, "ground", (110, 90, 70)),
        Label(3, "road", (80, 80, 80)),
        Label(4, "road_marking", (255, 255, 255)),
        Label(5, "sidewalk", (180, 180, 170)),
        Label(6, "curb", (220, 200, 120)),
        Label(7, "neighbour", (150, 100, 200)),
        Label(8, "tree", (40, 160, 60)),
        Label(9, "pole", (250, 150, 50)),
        Label(10, "cable", (255, 60, 200)),
        Label(11, "vehicle", (230, 30, 30)),
        Label(12, "fixture", (0, 200, 200)),
    ),
    "scene-level class of a pixel: the inspected building, or the city context around it",
)

LABEL_SETS: dict[str, LabelSet] = {
    s.name: s for s in (COMPONENT_CLASS, COMPONENT, DAMAGE_STATE, DAMAGE, SCENE)
}


def paper_component_id(cls: ComponentClass) -> int:
    """The ``component`` (paper key) label id of a fine component class."""
    return COMPONENT.by_name(PAPER_COMPONENT_OF[cls]).id


def _paper_component_lut() -> np.ndarray:
    lut = np.array([paper_component_id(c) for c in ComponentClass], np.uint8)
    ids = [lab.id for lab in COMPONENT_CLASS.labels]
    if [int(c) for c in ComponentClass] != ids:  # the table is indexed by class id
        raise ValueError("ComponentClass and the component_class label set disagree")
    lut.flags.writeable = False
    return lut


#: ``component`` (paper key) label id by ``component_class`` id, (len(ComponentClass),)
#: uint8, read-only: ``np.take(PAPER_COMPONENT_LUT, classes)`` maps a class image.
PAPER_COMPONENT_LUT: np.ndarray = _paper_component_lut()

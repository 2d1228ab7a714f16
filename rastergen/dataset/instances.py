"""The instance table: what every id of a frame's ``labels/instance`` image is.

``labels/instance/*.png`` holds 16-bit instance ids, one per mesh object of the scene.
``buildings/<b>.json``'s ``instances`` lists every id the building's frames can show,
sorted by id, so that an instance pixel resolves to its component or city object:

* every entry: ``id``, ``name`` and ``scene`` (the ``scene`` label: ``building``,
  ``tree``, ``vehicle``, ...), and ``scene_id``, that label's id;
* a building component (``scene`` ``building``) also: ``class`` and ``class_id`` (the
  fine ``component_class`` label), ``component`` and ``component_id`` (the paper's
  key, the ``component`` label), ``story``, ``facade``, ``bay``, ``axis``, ``parent``
  (the instance id of the wall an opening element sits in) and ``damage_state`` (DS 0-3;
  ``null`` for a component that is not assessed, such as a window or a balcony, and in
  an undamaged dataset). Its pixels in ``labels/damage_state`` hold
  ``damage_state + 1``, 0 where it is ``null``;
* a damaged component also its damage parameters (the paper's Table 4): ``drift``,
  ``crack_width_mm``, ``crack_length_ratio``, ``crack_count``,
  ``spall_radius_ratio``, ``spall_area_ratio`` and ``exposed_rebar``.

The table is made from the scene's meshes, whose ids and labels the renderer draws,
so it says what the pixels say (``tests/dataset/test_instances.py`` joins every id
present in a dataset's instance images to it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rastergen.core.scene import SceneMesh
from rastergen.geometry import Building
from rastergen.labels import (
    COMPONENT,
    COMPONENT_CLASS,
    SCENE,
    ComponentClass,
    paper_component_id,
)

#: the damage table's columns that the instance table repeats (the paper's Table 4)
DAMAGE_COLUMNS = (
    "drift",
    "crack_width_mm",
    "crack_length_ratio",
    "crack_count",
    "spall_radius_ratio",
    "spall_area_ratio",
    "exposed_rebar",
)


def instance_table(
    building: Building, meshes: Sequence[SceneMesh], damage: Sequence[dict[str, Any]] = ()
) -> list[dict[str, Any]]:
    """The ``instances`` of ``building`` in the scene of ``meshes`` (module docstring);
    ``damage``: the building's damage table (``damage_table``), by component name."""
    components = {c.instance_id: c for c in building.components}
    rows = {r["component"]: r for r in damage}
    out: dict[int, dict[str, Any]] = {}
    for m in meshes:
        iid = int(m.instance_id)
        if iid == 0 or iid in out:  # a component's spall reliefs share its id
            continue
        entry: dict[str, Any] = {
            "id": iid,
            "name": m.name,
            "scene": SCENE.labels[m.scene_class].name,
            "scene_id": int(m.scene_class),
        }
        c = components.get(iid)
        if c is not None:
            cls = ComponentClass(m.component_class)
            entry.update(
                {
                    "name": c.name,
                    "class": COMPONENT_CLASS.labels[cls].name,
                    "class_id": int(cls),
                    "component": COMPONENT.labels[paper_component_id(cls)].name,
                    "component_id": paper_component_id(cls),
                    "story": c.story,
                    "facade": c.facade,
                    "bay": c.bay,
                    "axis": c.axis,
                    "parent": c.parent,
                    # the label the pixels carry: DS + 1, 0 for not assessed
                    "damage_state": m.damage_state - 1 if m.damage_state > 0 else None,
                }
            )
            row = rows.get(c.name)
            if row is not None:
                entry.update({k: row[k] for k in DAMAGE_COLUMNS})
        out[iid] = entry
    return [out[i] for i in sorted(out)]

"""Every instance id in a dataset resolves: each id of every frame's ``labels/instance``
image is in its building's ``instances`` table, and the table says what the other label
images say at that id's pixels (component class, paper component, damage state,
scene class); damaged components carry their damage table's parameters."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from rastergen.dataset.schema import BUILDING_SCHEMA

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, testbed_dataset) -> Path:
    """The bundled testbed (damaged, in its city) at 160x120: a UAV ring around it and a
    ring far out, whose frames take in the street (trees, cars, neighbours)."""
    far = {
        "plan": {
            "kind": "uav_survey",
            "name": "far",
            "rings": 1,
            "views_per_ring": 4,
            "standoff_m": 30,
        }
    }
    return testbed_dataset(tmp_path_factory.mktemp("instances"), 160, 120, [far])


def _read(dataset: Path, rel: str) -> np.ndarray:
    return cv2.imread(str(dataset / rel), cv2.IMREAD_UNCHANGED)


def test_every_instance_pixel_joins_the_table_and_agrees_with_the_labels(dataset):
    import jsonschema

    record = json.loads((dataset / "buildings" / "b00.json").read_text(encoding="utf-8"))
    jsonschema.validate(record, BUILDING_SCHEMA)
    table = {e["id"]: e for e in record["instances"]}
    assert len(table) == len(record["instances"])  # one entry per id
    seen: set[int] = set()
    for line in (dataset / "manifest.jsonl").read_text(encoding="utf-8").splitlines():
        files = json.loads(line)["files"]
        instance = _read(dataset, files["instance"])
        assert instance.dtype == np.uint16
        labels = {
            name: _read(dataset, files[name])
            for name in ("component_class", "component", "damage_state", "scene")
        }
        for iid in np.unique(instance):
            at = instance == iid
            if iid == 0:  # sky and the untagged ground: not a component
                assert not labels["component_class"][at].any()
                continue
            assert int(iid) in table, f"instance {iid} of {files['instance']} not in the table"
            e = table[int(iid)]
            seen.add(int(iid))
            want = {
                "component_class": e.get("class_id", 0),
                "component": e.get("component_id", 0),
                "damage_state": 0 if e.get("damage_state") is None else e["damage_state"] + 1,
                "scene": e["scene_id"],
            }
            for name, value in want.items():
                got = np.unique(labels[name][at])
                assert got.tolist() == [value], (iid, e["name"], name, got)
    scenes = {table[i]["scene"] for i in seen}
    assert "building" in scenes and len(scenes) >= 3  # components and city objects
    # every damage table row is a component of the table, with its parameters
    by_name = {e["name"]: e for e in record["instances"]}
    for row in record["damage"]:
        e = by_name[row["component"]]
        assert e["damage_state"] == row["damage_state"]
        assert e["crack_width_mm"] == row["crack_width_mm"]
        assert e["exposed_rebar"] == row["exposed_rebar"]
    assert {r["damage_state"] for r in record["damage"]} - {0}  # some damage to join
    # an opening element names the wall it sits in
    walls = {e["id"] for e in record["instances"] if e.get("class") == "wall"}
    parents = [e["parent"] for e in record["instances"] if e.get("parent") is not None]
    assert parents and set(parents) <= walls

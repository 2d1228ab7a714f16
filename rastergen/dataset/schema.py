"""JSON schemas (draft 2020-12) of a dataset's ``labels.json``, ``manifest.jsonl``
lines and ``buildings/<b>.json`` (its instance table included), for users who load a
dataset with their own tools (and for the tests)."""

from __future__ import annotations

_MATRIX3 = {
    "type": "array",
    "minItems": 3,
    "maxItems": 3,
    "items": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}},
}
_VEC3 = {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}}

LABELS_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "rastergen labels.json",
    "type": "object",
    "required": ["component_class", "component", "damage_state", "damage", "scene"],
    "additionalProperties": {
        "type": "object",
        "required": ["name", "description", "labels"],
        "properties": {
            "name": {"type": "string"},
            "description": {"type": "string"},
            "labels": {
                "type": "array",
                "minItems": 1,
                "items": {
                    "type": "object",
                    "required": ["id", "name", "color"],
                    "additionalProperties": False,
                    "properties": {
                        "id": {"type": "integer", "minimum": 0},
                        "name": {"type": "string"},
                        "color": {
                            "type": "array",
                            "minItems": 3,
                            "maxItems": 3,
                            "items": {"type": "integer", "minimum": 0, "maximum": 255},
                        },
                    },
                },
            },
        },
    },
}

MANIFEST_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "rastergen manifest.jsonl line (one frame)",
    "type": "object",
    "required": [
        "frame",
        "building",
        "split",
        "plan",
        "kind",
        "waypoint",
        "pose",
        "camera",
        "sun",
        "seed",
        "backend",
        "files",
    ],
    "additionalProperties": False,
    "properties": {
        "frame": {"type": "string", "pattern": "^b[0-9]{2,}_.+_[0-9]{4,}$"},
        "building": {"type": "string", "pattern": "^b[0-9]{2,}$"},
        "split": {"enum": ["train", "test"]},
        "plan": {"type": "string"},
        "kind": {"enum": ["uav_survey", "facade_pass", "ground", "waypoints"]},
        "waypoint": {"type": "integer", "minimum": 0},
        "pose": {
            "type": "object",
            "required": ["x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg"],
            "properties": {
                k: {"type": "number"} for k in ("x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg")
            },
        },
        "camera": {
            "type": "object",
            "required": [
                "width",
                "height",
                "K",
                "distortion",
                "R_world_to_camera",
                "t_world_to_camera",
                "center_world",
                "near",
                "far",
            ],
            "properties": {
                "width": {"type": "integer", "minimum": 1},
                "height": {"type": "integer", "minimum": 1},
                "K": _MATRIX3,
                "R_world_to_camera": _MATRIX3,
                "t_world_to_camera": _VEC3,
                "center_world": _VEC3,
                "distortion": {
                    "type": "object",
                    "required": ["k1", "k2", "p1", "p2", "k3"],
                    "additionalProperties": {"type": "number"},
                },
                "near": {"type": "number", "exclusiveMinimum": 0},
                "far": {"type": "number", "exclusiveMinimum": 0},
            },
        },
        "sun": {"type": "object"},
        "seed": {"type": "string"},
        "backend": {"type": "string"},
        # render.output format jpg: the quality drawn for this frame
        "jpeg_quality": {"type": "integer", "minimum": 1, "maximum": 100},
        # render.camera_model: the values drawn (and metered) for this frame
        "camera_model": {
            "type": "object",
            "required": [
                "exposure",
                "white_balance",
                "vignetting",
                "chromatic_aberration",
            ],
            "additionalProperties": False,
            "properties": {
                "exposure": {
                    "type": "object",
                    "required": ["mode", "ev", "scale"],
                    "properties": {
                        "mode": {"enum": ["manual", "auto"]},
                        "ev": {"type": "number"},
                        "scale": {"type": "number", "exclusiveMinimum": 0},
                        "metered_ev": {"type": "number"},
                        "compensation_ev": {"type": "number"},
                        "key": {"type": "number"},
                        "metering": {"enum": ["mean_log", "percentile"]},
                        "metered_luminance": {"type": "number"},
                    },
                },
                "white_balance": {
                    "type": "object",
                    "required": ["gain_r", "gain_b"],
                    "properties": {
                        "gain_r": {"type": "number"},
                        "gain_b": {"type": "number"},
                        "temperature_k": {"type": "number"},
                        "total_gains": _VEC3,
                    },
                },
                "vignetting": {
                    "type": "object",
                    "required": ["strength"],
                    "properties": {"strength": {"type": "number"}},
                },
                "chromatic_aberration": {
                    "type": "object",
                    "required": ["lateral_px"],
                    "properties": {"lateral_px": {"type": "number"}},
                },
                "motion_blur": {
                    "type": "object",
                    "required": ["speed_m_s", "exposure_s", "direction_world", "max_px"],
                    "properties": {
                        "speed_m_s": {"type": "number"},
                        "exposure_s": {"type": "number"},
                        "direction_world": _VEC3,
                        "max_px": {"type": "number"},
                    },
                },
                "defocus": {
                    "type": "object",
                    "required": ["f_number", "focus_m", "focal_mm", "max_radius_px"],
                    "properties": {
                        k: {"type": "number"}
                        for k in ("f_number", "focus_m", "focal_mm", "max_radius_px")
                    },
                },
                "noise": {
                    "type": "object",
                    "required": ["full_well_e", "read_noise_e"],
                    "properties": {
                        "full_well_e": {"type": "number"},
                        "read_noise_e": {"type": "number"},
                    },
                },
            },
        },
        "pixels": {  # label pixels of the frame per set and label name (nonzero only)
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "additionalProperties": {"type": "integer", "minimum": 1},
            },
        },
        "files": {
            "type": "object",
            "anyOf": [  # the label sets one file each, or packed (dataset.pack_labels)
                {"required": ["rgb", "component", "damage_state", "damage", "instance"]},
                {"required": ["rgb", "packed", "instance"]},
            ],
            "required": ["depth_mm"],
            "additionalProperties": {"type": "string"},
        },
    },
}

_NUMBER_OR_NULL = {"type": ["number", "null"]}
_INT_OR_NULL = {"type": ["integer", "null"]}

#: one entry of ``buildings/<b>.json``'s ``instances`` (``rastergen.dataset.instances``):
#: what an id of ``labels/instance`` is
INSTANCE_SCHEMA = {
    "type": "object",
    "required": ["id", "name", "scene", "scene_id"],
    "additionalProperties": False,
    "properties": {
        "id": {"type": "integer", "minimum": 1, "maximum": 65535},  # the 16-bit pixel
        "name": {"type": "string"},  # e.g. wall/south/s1/b0, tree/3
        "scene": {"type": "string"},  # its scene label's name
        "scene_id": {"type": "integer", "minimum": 0},  # its scene label's id
        # a building component's
        "class": {"type": "string"},  # component_class label name
        "class_id": {"type": "integer", "minimum": 1},
        "component": {"type": "string"},  # the paper's key (component label)
        "component_id": {"type": "integer", "minimum": 1},
        "story": {"type": "integer", "minimum": 1},
        "facade": {"enum": ["south", "east", "north", "west", None]},
        "bay": _INT_OR_NULL,
        "axis": {"enum": ["x", "y", "z", None]},
        "parent": _INT_OR_NULL,  # the wall an opening element sits in
        "damage_state": {"enum": [0, 1, 2, 3, None]},  # DS; None: not assessed
        # a damaged component's parameters (the paper's Table 4)
        "drift": _NUMBER_OR_NULL,
        "crack_width_mm": {"type": "number", "minimum": 0},
        "crack_length_ratio": {"type": "number", "minimum": 0},
        "crack_count": {"type": "integer", "minimum": 0},
        "spall_radius_ratio": {"type": "number", "minimum": 0},
        "spall_area_ratio": {"type": "number", "minimum": 0},
        "exposed_rebar": {"type": "boolean"},
    },
}

#: ``buildings/<b>.json``: the building's record (``BuildingRun.record``) and split
BUILDING_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "rastergen buildings/<b>.json (one building)",
    "type": "object",
    "required": ["id", "split", "spec", "seed", "instances"],
    "properties": {
        "id": {"type": "string", "pattern": "^b[0-9]{2,}$"},
        "split": {"type": "string"},
        "spec": {"type": "object"},
        "seed": {"type": "string"},
        "instances": {"type": "array", "items": INSTANCE_SCHEMA},
        "damage": {"type": "array", "items": {"type": "object"}},
        "ground_motion": {"type": "object"},
        "peak_drift": {"type": "object"},
        "response": {"type": "object"},
    },
}

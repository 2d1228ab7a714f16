"""Run configs: YAML files, read with the safe loader, validated into typed models.

A run config names one building, either concretely or as a family plus the
run's seed (or, for ``rastergen generate``, a list in ``dataset.buildings``)::

    seed: 3
    building: corner-1          # a bundled preset, a path, or an inline BuildingSpec
    # family: corner            # ... or a bundled family, a path, or an inline family
    geometry: {texel_mm: 2.0}

A string for ``building`` names a bundled preset (``configs/buildings/NAME.yaml``)
or a YAML file relative to the config; a string for ``family`` names a bundled
family (``configs/families/NAME.yaml``) or a file. Every problem is reported as
``field: value; what is allowed`` through ``ConfigError``.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, Field, ValidationError, model_validator

from rastergen.errors import ConfigError
from rastergen.resources import config_path
from rastergen.seeding import Seeds
from rastergen.spec.building import BuildingSpec, FieldProblem, SpecModel
from rastergen.spec.damage import DamageOptions
from rastergen.spec.dataset import DatasetOptions, SceneOptions
from rastergen.spec.family import BuildingFamily, field_shape
from rastergen.spec.plans import PLAN_KINDS
from rastergen.spec.render import RenderOptions
from rastergen.spec.structure import GroundMotionSpec, LocalOptions
from rastergen.spec.sweep import SweepSpec


class GeometryOptions(SpecModel):
    texel_mm: float = Field(
        2.0, ge=0.25, le=100.0, description="texture density on every component (mm per texel)"
    )


class StructureOptions(SpecModel):
    ground_motion: GroundMotionSpec = GroundMotionSpec()
    local: LocalOptions = LocalOptions()
    global_timeout_s: float = Field(
        1800.0, gt=0, le=86400, description="time limit of each direction's time history"
    )


class RunConfig(SpecModel):
    seed: int = Field(0, ge=0, le=2**63 - 1, description="root seed of the run")
    building: BuildingSpec | None = None
    family: BuildingFamily | None = None
    geometry: GeometryOptions = GeometryOptions()
    render: RenderOptions = RenderOptions()
    structure: StructureOptions = StructureOptions()
    damage: DamageOptions = DamageOptions()
    scene: SceneOptions = SceneOptions()
    dataset: DatasetOptions | None = None
    sweep: SweepSpec | None = None

    @model_validator(mode="after")
    def _one_source(self) -> RunConfig:
        listed = None if self.dataset is None else self.dataset.buildings
        if listed is not None:
            if self.building is not None or self.family is not None:
                raise FieldProblem(
                    "building", "give 'dataset.buildings' or one of 'building' and 'family'"
                )
            if not listed:
                raise FieldProblem("dataset.buildings", "empty; name at least one building")
        elif (self.building is None) == (self.family is None):
            raise FieldProblem("building", "give exactly one of 'building' and 'family'")
        if self.dataset is not None:
            try:
                self.dataset.check_indices(self.building_count())
            except FieldProblem as err:
                raise FieldProblem(f"dataset.{err.path}", err.message) from None
        if self.sweep is not None and self.sweep.scoring.building >= self.building_count():
            raise FieldProblem(
                "sweep.scoring.building",
                f"{self.sweep.scoring.building}; allowed: 0..{self.building_count() - 1}",
            )
        return self

    def building_count(self) -> int:
        if self.dataset is not None and self.dataset.buildings is not None:
            return len(self.dataset.buildings)
        return 1

    def dataset_building_spec(self, index: int) -> BuildingSpec:
        """Building ``index`` of the dataset: from ``dataset.buildings``, or the config's
        own building for index 0."""
        if self.dataset is not None and self.dataset.buildings is not None:
            return self.dataset.buildings[index]
        if index != 0:
            raise IndexError(index)
        return self.building_spec()

    def building_seeds(self, index: int = 0) -> Seeds:
        return Seeds(self.seed).child("building", index)

    def building_spec(self) -> BuildingSpec:
        """The concrete building: as given, or the family realised with this run's seed
        (the first of ``dataset.buildings`` when the config lists them)."""
        if self.building is None and self.family is None:
            assert self.dataset is not None and self.dataset.buildings
            return self.dataset.buildings[0]
        return self._spec

    @cached_property
    def _spec(self) -> BuildingSpec:
        if self.building is not None:
            return self.building
        assert self.family is not None
        seeds = self.building_seeds().child("family")
        try:
            return self.family.sample(seeds)
        except ValidationError as err:
            problems = format_errors(err, ("family", "parameters"), BuildingSpec)
            head = f"family {self.family.name!r} with seed {self.seed} gives an impossible building"
            raise ConfigError([head, *problems]) from None


# -- loading -----------------------------------------------------------------------


def read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError([f"file not found: {path}"]) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError([f"cannot read {path}: {err}"]) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(err, "problem", None) or str(err)
        raise ConfigError([f"{where}: malformed YAML: {problem}"]) from None


def _mapping(data: Any, path: Path) -> dict[str, Any]:
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise ConfigError([f"{path}: expected a mapping of config fields, got {kind}"])
    return data


def _reference(value: str, kind: str, base: Path) -> Path:
    """A bundled preset/family name, or a file path relative to the referring config."""
    candidate = (base / value).expanduser()
    if value.endswith((".yaml", ".yml")) or "/" in value:
        if candidate.is_file():
            return candidate
        raise ConfigError([f"{kind}: {value!r}: file not found ({candidate})"])
    bundled = config_path("buildings" if kind == "building" else "families", f"{value}.yaml")
    if bundled.is_file():
        return bundled
    names = ", ".join(sorted(p.stem for p in bundled.parent.glob("*.yaml")))
    raise ConfigError([f"{kind}: {value!r} is not a bundled {kind}; allowed: {names} or a path"])


def _resolve(data: dict[str, Any], base: Path) -> dict[str, Any]:
    data = dict(data)
    if isinstance(data.get("building"), str):
        ref = _reference(data["building"], "building", base)
        loaded = _mapping(read_yaml(ref), ref)
        data["building"] = loaded.get("building", loaded)
    if isinstance(data.get("family"), str):
        ref = _reference(data["family"], "family", base)
        data["family"] = _mapping(read_yaml(ref), ref)
    dataset = data.get("dataset")
    if isinstance(dataset, dict) and isinstance(dataset.get("buildings"), list):
        items = []
        for item in dataset["buildings"]:
            if isinstance(item, str):
                ref = _reference(item, "building", base)
                loaded = _mapping(read_yaml(ref), ref)
                item = loaded.get("building", loaded)
            items.append(item)
        data["dataset"] = {**dataset, "buildings": items}
    return data


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> RunConfig:
    """Read, resolve and validate a run config; raises ``ConfigError`` naming every problem.

    ``overrides`` (e.g. from command-line flags) are merged into the file's data before
    validation, so they are checked and reported exactly like the file's own values.
    """
    path = Path(path)
    data = _resolve(_mapping(read_yaml(path), path), path.parent)
    return parse_config(_merge(data, overrides or {}), source=str(path))


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def parse_config(data: dict[str, Any], source: str | None = None) -> RunConfig:
    try:
        config = RunConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_errors(err, (), RunConfig), source) from None
    config.building_spec()  # a family that cannot give a valid building is bad input too
    return config


# -- error messages ----------------------------------------------------------------


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The spec model class reached by following ``loc`` from ``model``."""
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        _, cls = field_shape(field.annotation)
        if cls is None:
            return None
        model = cls
    return model


def _value(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _untagged(loc: tuple) -> tuple:
    """``loc`` without the tag pydantic inserts after a tagged union (``plan.uav_survey.x``
    -> ``plan.x``): the user wrote the tag as the ``kind`` field, not as a key."""
    tags = set(PLAN_KINDS)
    return tuple(p for k, p in enumerate(loc) if not (k and loc[k - 1] == "plan" and p in tags))


def format_errors(err: ValidationError, prefix: tuple, model: type[BaseModel]) -> list[str]:
    """One line per problem: ``field.path: value; what is allowed``."""
    lines: list[str] = []
    for e in err.errors():
        loc = _untagged(tuple(e["loc"]))
        path = ".".join(str(p) for p in (*prefix, *loc))
        ctx_error = (e.get("ctx") or {}).get("error")
        if isinstance(ctx_error, FieldProblem):
            full = f"{path}.{ctx_error.path}" if path else ctx_error.path
            lines.append(f"{full}: {ctx_error.message}")
        elif e["type"] == "extra_forbidden":
            parent = _model_at(model, loc[:-1])
            allowed = ", ".join(parent.model_fields) if parent else "see the docs"
            lines.append(f"{path}: unknown field; allowed fields here: {allowed}")
        elif e["type"] == "missing":
            lines.append(f"{path}: required field is missing")
        else:
            msg = e["msg"].replace("Input should be", "must be")
            lines.append(f"{path}: got {_value(e['input'])}; {msg}")
    return lines

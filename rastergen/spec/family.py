"""``BuildingFamily``: ranges and distributions over ``BuildingSpec`` parameters.

A family's ``parameters`` is a tree shaped like a ``BuildingSpec`` in which any
value may be replaced by a distribution::

    stories: {integers: [4, 5]}
    bay_widths_x: {uniform: [3.5, 4.5], step: 0.05, per: bay_x}
    finish:
      paint: {choice: ["#d8c8a8", "#b9c7b0"]}

Distributions: ``uniform: [lo, hi]``, ``normal: [mean, std]`` (optional ``clip:
[lo, hi]``), ``integers: [lo, hi]`` (inclusive) and ``choice: [...]`` (optional
``weights``); ``step`` rounds a number to a multiple of it; ``per: bay_x | bay_y
| story`` draws one value per bay or story, giving a list. A choice may pick whole
sub-trees, which may hold distributions of their own.

Each value draws from its own seed stream keyed by its path in the tree, so
adding or removing a parameter never changes the others' values.
"""

from __future__ import annotations

import types
import typing
from abc import abstractmethod
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, ValidationError, model_validator

from rastergen.seeding import Seeds
from rastergen.spec.building import BuildingSpec, FieldProblem, SpecModel

Per = Literal["bay_x", "bay_y", "story"]
_COUNT_OF: dict[str, str] = {"bay_x": "bays_x", "bay_y": "bays_y", "story": "stories"}
_KINDS = ("uniform", "normal", "integers", "choice")


class _Dist(SpecModel):
    per: Per | None = None

    def draw(self, rng: np.random.Generator, n: int | None) -> Any:
        values = [self.one(rng) for _ in range(1 if n is None else n)]
        return values[0] if n is None else values

    @abstractmethod
    def one(self, rng: np.random.Generator) -> Any:
        """One draw from this distribution."""

    def _round(self, x: float, step: float | None) -> float:
        if step is not None:
            x = round(x / step) * step
        return round(float(x), 9)


class Uniform(_Dist):
    uniform: Annotated[list[float], Field(min_length=2, max_length=2)]
    step: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        if self.uniform[0] > self.uniform[1]:
            raise FieldProblem("uniform", f"{self.uniform}: lower bound above upper bound")
        return self

    def one(self, rng: np.random.Generator) -> float:
        return self._round(rng.uniform(self.uniform[0], self.uniform[1]), self.step)


class Normal(_Dist):
    normal: Annotated[list[float], Field(min_length=2, max_length=2)]
    clip: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    step: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _valid(self) -> Normal:
        if self.normal[1] < 0:
            raise FieldProblem("normal", f"standard deviation {self.normal[1]} must be >= 0")
        if self.clip is not None and self.clip[0] > self.clip[1]:
            raise FieldProblem("clip", f"{self.clip}: lower bound above upper bound")
        return self

    def one(self, rng: np.random.Generator) -> float:
        x = rng.normal(self.normal[0], self.normal[1])
        if self.clip is not None:
            x = float(np.clip(x, self.clip[0], self.clip[1]))
        return self._round(x, self.step)


class Integers(_Dist):
    integers: Annotated[list[int], Field(min_length=2, max_length=2)]

    @model_validator(mode="after")
    def _ordered(self) -> Integers:
        if self.integers[0] > self.integers[1]:
            raise FieldProblem("integers", f"{self.integers}: lower bound above upper bound")
        return self

    def one(self, rng: np.random.Generator) -> int:
        return int(rng.integers(self.integers[0], self.integers[1], endpoint=True))


class Choice(_Dist):
    choice: list[Any] = Field(min_length=1)
    weights: list[float] | None = None

    @model_validator(mode="after")
    def _weights(self) -> Choice:
        w = self.weights
        if w is not None and (len(w) != len(self.choice) or min(w) < 0 or sum(w) <= 0):
            raise FieldProblem("weights", f"{w}: need {len(self.choice)} non-negative weights")
        return self

    def one(self, rng: np.random.Generator) -> Any:
        p = None if self.weights is None else np.asarray(self.weights) / sum(self.weights)
        return self.choice[int(rng.choice(len(self.choice), p=p))]


_DIST_OF: dict[str, type[_Dist]] = {
    "uniform": Uniform,
    "normal": Normal,
    "integers": Integers,
    "choice": Choice,
}


def _is_dist(node: Any) -> bool:
    return isinstance(node, dict) and any(k in node for k in _KINDS)


def _parse_dist(node: dict[str, Any], path: str) -> _Dist:
    kinds = [k for k in _KINDS if k in node]
    if len(kinds) > 1:
        raise FieldProblem(path, f"names several distributions {kinds}; give one")
    try:
        return _DIST_OF[kinds[0]].model_validate(node)
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(p) for p in first["loc"])
        ctx_err = first.get("ctx", {}).get("error")
        msg = ctx_err.message if isinstance(ctx_err, FieldProblem) else first["msg"]
        raise FieldProblem(f"{path}.{loc}" if loc else path, msg) from None


def _strip(annotation: Any) -> Any:
    while typing.get_origin(annotation) is Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def field_shape(annotation: Any) -> tuple[str, type[BaseModel] | None]:
    """('model', cls) | ('models', cls) for a list of models | ('leaf', None)."""
    annotation = _strip(annotation)
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            kind, cls = field_shape(arg)
            if cls is not None:
                return kind, cls
        return "leaf", None
    if origin is list:
        inner = _strip(typing.get_args(annotation)[0])
        if isinstance(inner, type) and issubclass(inner, BaseModel):
            return "models", inner
        return "leaf", None
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "model", annotation
    return "leaf", None


def _check_tree(node: Any, model: type[BaseModel], path: str) -> None:
    """Every key of a template must be a field of the spec model at that place."""
    if not isinstance(node, dict):
        raise FieldProblem(path, f"{node!r}: expected a mapping of {model.__name__} fields")
    for key, value in node.items():
        if key not in model.model_fields:
            allowed = ", ".join(model.model_fields)
            raise FieldProblem(f"{path}.{key}", f"unknown field; allowed: {allowed}")
        kind, cls = field_shape(model.model_fields[key].annotation)
        _check_value(value, kind, cls, f"{path}.{key}")


def _check_value(value: Any, kind: str, cls: type[BaseModel] | None, path: str) -> None:
    if _is_dist(value):
        dist = _parse_dist(value, path)
        if isinstance(dist, Choice) and kind != "leaf":
            for k, option in enumerate(dist.choice):
                _check_value(option, kind, cls, f"{path}.choice.{k}")
    elif cls is None:  # a leaf: pydantic checks it when the sample is validated
        return
    elif kind == "model" and isinstance(value, dict):
        _check_tree(value, cls, path)
    elif kind == "models" and isinstance(value, list):
        for k, item in enumerate(value):
            _check_tree(item, cls, f"{path}.{k}")


class BuildingFamily(SpecModel):
    """An archetype: distributions over building parameters; plus a seed, one ``BuildingSpec``."""

    name: str = Field(min_length=1, max_length=60, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    parameters: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _valid_tree(self) -> BuildingFamily:
        _check_tree(self.parameters, BuildingSpec, "parameters")
        return self

    def sample_parameters(self, seeds: Seeds) -> dict[str, Any]:
        """One realisation as a plain tree (before validation)."""
        counts: dict[str, int] = {}
        tree: dict[str, Any] = {}
        for key in ("stories", "bays_x", "bays_y"):  # counts first: ``per`` lists need them
            if key in self.parameters:
                tree[key] = _sample(self.parameters[key], (key,), seeds, counts)
            counts[key] = tree.get(key, BuildingSpec.model_fields[key].default)
        for key, node in self.parameters.items():
            if key not in tree:
                tree[key] = _sample(node, (key,), seeds, counts)
        tree.setdefault("name", f"{self.name}-{seeds.root}")
        return tree

    def sample(self, seeds: Seeds) -> BuildingSpec:
        """One concrete building; raises ``pydantic.ValidationError`` if it is impossible."""
        return BuildingSpec.model_validate(self.sample_parameters(seeds))


def _sample(node: Any, path: tuple[str, ...], seeds: Seeds, counts: dict[str, int]) -> Any:
    if _is_dist(node):
        dist = _parse_dist(node, ".".join(path))
        n = None if dist.per is None else counts[_COUNT_OF[dist.per]]
        value = dist.draw(seeds.child(*path).rng(), n)
        if isinstance(dist, Choice):  # a chosen sub-tree may hold distributions itself
            value = _sample(value, (*path, "chosen"), seeds, counts)
        return value
    if isinstance(node, dict):
        return {k: _sample(v, (*path, k), seeds, counts) for k, v in node.items()}
    if isinstance(node, list):
        return [_sample(v, (*path, str(i)), seeds, counts) for i, v in enumerate(node)]
    return node

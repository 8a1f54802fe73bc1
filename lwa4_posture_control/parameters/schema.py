"""A node's parameter schema: ``config/<node>.parameters.yaml``, generate_parameter_library's format.

The file's one top-level key is the node's name. A leaf (a mapping whose ``type`` is a string)
is one parameter; other mappings nest, giving dotted names (``trajectory.type``) as ROS 2
flattens nested ``ros__parameters``. A leaf's keys, as the library spells them:

- ``type``: bool, int, double, string, bool_array, int_array, double_array, string_array;
- ``default_value``: its value when not given; absent: optional, left unset unless given;
- ``description``: for ``ros2 param describe`` and docs/parameters.md (units in brackets);
- ``read_only``: true: start-up only; false: also changeable at runtime (``ros2 param set``);
- ``validation``: the library's built-in validators (``validators.py``).

``Schema.validate`` applies the typing rule and the validators to a flat dict of values, the
same for a node's declared parameters and an offline ``--params`` file.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml

from .. import resources
from ..errors import InvalidInput
from . import validators
from .validators import ROS_TYPE_NAMES, TypeMismatch

LEAF_KEYS = ("type", "default_value", "description", "read_only", "validation",
             "additional_constraints")
SCHEMA_SUFFIX = ".parameters.yaml"


class ParameterError(InvalidInput):
    """A parameter value the schema (or a check of the code using it) refuses.

    ``str()``: ``parameter <name> <reason>``; ``line(node)``: the one start-up error line
    ``<node>: error: parameter <name>: <reason>; accepted: <accepted>``.
    """

    def __init__(self, parameter: str, reason: str, accepted: str = ""):
        self.parameter, self.reason, self.accepted = parameter, one_line(reason), accepted
        super().__init__(f"parameter {parameter} {self.reason}")

    def line(self, node_name: str | None = None) -> str:
        head = f"{node_name}: error: " if node_name else ""
        tail = f"; accepted: {self.accepted}" if self.accepted else ""
        return one_line(f"{head}parameter {self.parameter}: {self.reason}{tail}")


def one_line(text) -> str:
    """``text`` with every run of whitespace (newlines too) as one space: an error line."""
    return " ".join(str(text).split())


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter of a schema (``default`` None: optional)."""

    name: str
    type: str
    default: Any
    description: str
    read_only: bool
    rules: Mapping[str, tuple]

    @property
    def optional(self) -> bool:
        return self.default is None

    @property
    def ros_type(self) -> str:
        """The ROS 2 type name (``double``, ``integer_array``, …)."""
        return ROS_TYPE_NAMES[self.type]

    @property
    def accepted(self) -> str:
        return validators.accepted(self.type, self.rules)

    def check(self, value) -> Any:
        """``value`` typed and validated, else ``ParameterError``."""
        try:
            value = validators.typed(self.type, value)
        except TypeMismatch as exc:
            raise ParameterError(self.name, str(exc), self.accepted) from None
        reason = validators.failure(self.type, self.rules, value)
        if reason:
            raise ParameterError(self.name, reason, self.accepted)
        return value


@dataclass(frozen=True)
class Schema:
    """The parameters of one node, in file order."""

    node: str
    parameters: Mapping[str, ParameterSpec]
    path: Path

    def __getitem__(self, name: str) -> ParameterSpec:
        return self.parameters[name]

    def __contains__(self, name: str) -> bool:
        return name in self.parameters

    def defaults(self) -> dict:
        """{name: default} of every parameter that has one (lists copied)."""
        return {p.name: (list(p.default) if isinstance(p.default, list) else p.default)
                for p in self.parameters.values() if not p.optional}

    @property
    def runtime(self) -> tuple:
        """Names of the parameters that may change at runtime (``read_only: false``)."""
        return tuple(p.name for p in self.parameters.values() if not p.read_only)

    def validate(self, values: Mapping[str, Any]) -> dict:
        """The defaults updated with ``values``, each known one typed and validated (in
        schema order, so the first bad one is reported); unknown names are passed through
        for the caller to judge; optional parameters not given stay absent."""
        merged = {**self.defaults(), **values}
        result = {}
        for name, spec in self.parameters.items():
            if name in merged and not (spec.optional and merged[name] is None):
                result[name] = spec.check(merged[name])
        result.update({k: v for k, v in merged.items() if k not in self.parameters})
        return result


def parse_schema(doc, path: Path | str = "<schema>") -> Schema:
    """A ``Schema`` from a parsed schema document (``ValueError`` naming what is wrong)."""
    if not isinstance(doc, dict) or len(doc) != 1:
        raise ValueError(f"{path}: expected one top-level key, the node's name")
    (node, tree), = doc.items()
    parameters: dict[str, ParameterSpec] = {}
    _parse_tree(tree, "", parameters, path)
    return Schema(str(node), parameters, Path(path))


def _parse_tree(tree, prefix: str, out: dict, path) -> None:
    if not isinstance(tree, dict) or not tree:
        raise ValueError(f"{path}: {prefix or 'the node'}: expected a mapping of parameters")
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(value.get("type"), str):
            out[name] = _leaf(name, value, path)
        else:
            _parse_tree(value, name + ".", out, path)


def _leaf(name: str, leaf: dict, path) -> ParameterSpec:
    unknown = set(leaf) - set(LEAF_KEYS)
    if unknown:
        raise ValueError(f"{path}: {name}: unknown key {sorted(unknown)[0]!r}; "
                         f"keys: {', '.join(LEAF_KEYS)}")
    kind = leaf["type"]
    if kind not in ROS_TYPE_NAMES:
        raise ValueError(f"{path}: {name}: unknown type {kind!r}; types: {', '.join(ROS_TYPE_NAMES)}")
    try:
        rules = validators.normalize(leaf.get("validation"))
    except ValueError as exc:
        raise ValueError(f"{path}: {name}: {exc}") from None
    spec = ParameterSpec(name, kind, None, " ".join(str(leaf.get("description", "")).split()),
                         bool(leaf.get("read_only", False)), rules)
    if leaf.get("default_value") is not None:
        try:
            default = spec.check(leaf["default_value"])
        except ParameterError as exc:
            raise ValueError(f"{path}: default_value of {exc}") from None
        spec = ParameterSpec(name, kind, default, spec.description, spec.read_only, rules)
    return spec


def load_schema(path: Path | str) -> Schema:
    """Read and check a schema file."""
    path = Path(path)
    with path.open() as stream:
        return parse_schema(yaml.safe_load(stream), path)


@functools.lru_cache(maxsize=None)
def node_schema(node: str) -> Schema:
    """The packaged schema of ``node`` (``config/<node>.parameters.yaml``), read once."""
    schema = load_schema(resources.config_path(node + SCHEMA_SUFFIX))
    if schema.node != node:
        raise ValueError(f"{schema.path}: top-level key {schema.node!r}, expected {node!r}")
    return schema

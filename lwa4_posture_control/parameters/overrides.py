"""ROS 2 parameter files (``<node>: ros__parameters:``): read one node's flat values, and
write a node's defaults in that layout (the packaged ``config/<node>.yaml``)."""

from __future__ import annotations

from pathlib import Path

import yaml

from ..errors import InvalidInput
from .schema import Schema

WIDTH = 100


def flatten(tree: dict, prefix: str = "") -> dict:
    """{'a': {'b': 1}} -> {'a.b': 1} (ROS 2 nested parameter names)."""
    flat = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def load_ros_parameters(path: str | Path, node: str) -> dict:
    """The flat ``ros__parameters`` of ``node`` in a ROS 2 parameter YAML file."""
    path = Path(path)
    with path.open() as fh:
        doc = yaml.safe_load(fh) or {}
    for key in (node, f"/{node}", "/**"):
        if key in doc and "ros__parameters" in doc[key]:
            return flatten(doc[key]["ros__parameters"] or {})
    raise InvalidInput(f"{path} has no '{node}: ros__parameters:' section")


def _flow(value) -> str:
    """A value as one line of YAML (quoted where YAML would read it as something else)."""
    return yaml.safe_dump(value, default_flow_style=True, width=10_000,
                          allow_unicode=True).strip().removesuffix("...").strip()


def _comment(text: str, indent: str) -> list[str]:
    lines, line = [], ""
    for word in text.split():
        if line and len(indent) + 2 + len(line) + 1 + len(word) > WIDTH:
            lines.append(f"{indent}# {line}")
            line = word
        else:
            line = f"{line} {word}" if line else word
    return lines + ([f"{indent}# {line}"] if line else [])


def defaults_file(schema: Schema, schema_name: str) -> str:
    """``config/<node>.yaml``: every parameter at its default in the ros__parameters layout,
    its description as a comment above it; optional ones commented out."""
    out = [f"# Parameters of the {schema.node} node at their defaults (ros__parameters layout).",
           f"# GENERATED from config/{schema_name} by tools/parameter_docs.py: edit the schema,",
           "# not this file. Copy it to override values (--ros-args --params-file FILE), or",
           "# pass -p name:=value; types are fixed (a double is written 1.0, not 1).",
           f"# Reference: docs/parameters.md. ros2 run lwa4_posture_control {schema.node} "
           f"--ros-args --params-file config/{schema.node}.yaml",
           f"{schema.node}:", "  ros__parameters:"]
    opened: list[str] = []
    for spec in schema.parameters.values():
        *groups, leaf = spec.name.split(".")
        common = 0
        while common < min(len(groups), len(opened)) and groups[common] == opened[common]:
            common += 1
        opened = opened[:common]
        for group in groups[common:]:
            out.append("    " + "  " * len(opened) + f"{group}:")
            opened.append(group)
        indent = "    " + "  " * len(groups)
        kind = f"{spec.ros_type}, runtime" if not spec.read_only else spec.ros_type
        out += _comment(f"{spec.description} ({kind})", indent)
        if spec.optional:
            out.append(f"{indent}# {leaf}: ...   (optional: not set by default)")
        else:
            out.append(f"{indent}{leaf}: {_flow(spec.default)}")
    return "\n".join(out) + "\n"

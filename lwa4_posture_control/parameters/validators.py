"""The typing rule and generate_parameter_library's built-in validators, ROS-free.

Each validator of a schema's ``validation`` mapping (``gt<>: [0.0]``, ``one_of<>: [[a, b]]``,
…) is checked here with the library's meaning (bounds inclusive, ``gt``/``lt`` strict); the
reason of a failure reads "must be …, got …", and ``accepted`` describes the valid values.
The typing rule is rclpy's for a declared type: a value has exactly the schema type (an
integer is not a double: write 500.0, not 500), and every double is finite.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

#: schema type -> the ROS 2 parameter type's name (``ros2 param describe``)
ROS_TYPE_NAMES = {"bool": "bool", "int": "integer", "double": "double", "string": "string",
                  "bool_array": "bool_array", "int_array": "integer_array",
                  "double_array": "double_array", "string_array": "string_array"}
SCALAR_TEXT = {"bool": "true or false", "int": "an integer", "double": "a finite number",
               "string": "a string"}
ELEMENT_TEXT = {"bool_array": "booleans", "int_array": "integers", "double_array": "finite numbers",
                "string_array": "strings"}
VALUE_BOUNDS = ("bounds", "gt", "gt_eq", "lt", "lt_eq")
ELEMENT_BOUNDS = ("element_bounds", "lower_element_bounds", "upper_element_bounds")
SIZE = ("fixed_size", "size_gt", "size_lt", "not_empty")
KNOWN = (*VALUE_BOUNDS, *ELEMENT_BOUNDS, *SIZE, "one_of", "subset_of", "unique")


class TypeMismatch(ValueError):
    """A value that does not have the schema type (the reason says what was expected)."""


def _is_element(kind: str, value) -> bool:
    if kind in ("bool", "bool_array"):
        return isinstance(value, bool)
    if kind in ("int", "int_array"):
        return isinstance(value, int) and not isinstance(value, bool)
    if kind in ("double", "double_array"):
        return isinstance(value, float)
    return isinstance(value, str)


def typed(kind: str, value) -> Any:
    """``value`` as a plain Python value of schema type ``kind`` (arrays as lists), else
    ``TypeMismatch``. Tuples and numpy arrays count as arrays; numpy scalars as Python ones."""
    if kind.endswith("_array"):
        if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
            raise TypeMismatch(f"must be a list of {ELEMENT_TEXT[kind]}, got {value!r}")
        items = [v.item() if hasattr(v, "item") and not isinstance(v, (str, bytes)) else v
                 for v in value]
        if not all(_is_element(kind, v) for v in items):
            hint = ""
            if kind == "double_array" and all(_is_element("int", v) for v in items):
                hint = f" (write {[float(v) for v in items]})"
            raise TypeMismatch(f"must be a list of {ELEMENT_TEXT[kind]} (type "
                               f"{ROS_TYPE_NAMES[kind]}){hint}, got {items!r}")
        if kind == "double_array" and not all(math.isfinite(v) for v in items):
            raise TypeMismatch(f"must hold finite numbers, got {items!r}")
        return items
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if not _is_element(kind, value):
        if kind == "double" and _is_element("int", value):
            raise TypeMismatch(f"must be a number of type double (write {float(value)!r}, not "
                               f"{value}), got {value!r}")
        what = "a number of type double" if kind == "double" else SCALAR_TEXT[kind]
        raise TypeMismatch(f"must be {what}, got {value!r}")
    if kind == "double" and not math.isfinite(value):
        raise TypeMismatch(f"must be a finite number, got {value!r}")
    return value


def normalize(validation) -> dict[str, tuple]:
    """A schema's ``validation`` mapping as {function: arguments}: the ``<>`` suffix dropped,
    ``null`` -> (), a scalar -> (scalar,), a list -> its items (as the library reads them).
    Unknown functions and bound validators used together with ``bounds`` are refused."""
    result = {}
    for key, args in (validation or {}).items():
        name = str(key).removesuffix("<>")
        if name not in KNOWN:
            raise ValueError(f"unknown validator {key!r}; known: {', '.join(KNOWN)}")
        result[name] = () if args is None else tuple(args) if isinstance(args, list) else (args,)
    if "bounds" in result and set(result) & {"gt", "gt_eq", "lt", "lt_eq"}:
        raise ValueError("bounds<> cannot be combined with gt<>, gt_eq<>, lt<> or lt_eq<>")
    return result


def _interval(rules: dict, names=VALUE_BOUNDS) -> tuple:
    """(lower, lower_strict, upper, upper_strict) of the bound validators (None: unbounded)."""
    lower = upper = None
    lower_strict = upper_strict = False
    for name, args in rules.items():
        if name not in names:
            continue
        if name in ("bounds", "element_bounds"):
            lower, upper = args
        elif name in ("gt", "gt_eq", "lower_element_bounds"):
            lower, lower_strict = args[0], name == "gt"
        else:
            upper, upper_strict = args[0], name == "lt"
    return lower, lower_strict, upper, upper_strict


def interval_text(lower, lower_strict, upper, upper_strict) -> str:
    """'> 0', '>= 0', 'in (0, 1]', '<= 99' or '' (no bound)."""
    if lower is not None and upper is not None:
        return f"in {'(' if lower_strict else '['}{lower:g}, {upper:g}{')' if upper_strict else ']'}"
    if lower is not None:
        return f"{'>' if lower_strict else '>='} {lower:g}"
    if upper is not None:
        return f"{'<' if upper_strict else '<='} {upper:g}"
    return ""


def _inside(value, lower, lower_strict, upper, upper_strict) -> bool:
    if lower is not None and (value < lower or (lower_strict and value == lower)):
        return False
    return upper is None or not (value > upper or (upper_strict and value == upper))


def _choices(args) -> list:
    return list(args[0]) if args and isinstance(args[0], (list, tuple)) else list(args)


def accepted(kind: str, rules: dict) -> str:
    """What the values of type ``kind`` under ``rules`` are, e.g. ``a finite number > 0
    (type double)`` or ``one of realtime, lockstep (type string)``."""
    type_name = f"(type {ROS_TYPE_NAMES[kind]})"
    if "one_of" in rules:
        return f"one of {', '.join(map(str, _choices(rules['one_of'])))} {type_name}"
    if not kind.endswith("_array"):
        bounds = interval_text(*_interval(rules))
        text = SCALAR_TEXT[kind] + (f" {bounds}" if bounds else "")
        if kind == "string" and "not_empty" in rules:
            text = "a non-empty string"
        return f"{text} {type_name}"
    parts = []
    if "fixed_size" in rules:
        parts.append(f"{rules['fixed_size'][0]} {ELEMENT_TEXT[kind]}")
    else:
        parts.append(f"a list of {ELEMENT_TEXT[kind]}")
    bounds = interval_text(*_interval(rules, ELEMENT_BOUNDS))
    if bounds:
        parts.append(f"each {bounds}")
    if "subset_of" in rules:
        parts.append(f"each one of {', '.join(map(str, _choices(rules['subset_of'])))}")
    if "unique" in rules:
        parts.append("distinct")
    if "not_empty" in rules:
        parts.append("at least one")
    if "size_gt" in rules:
        parts.append(f"more than {rules['size_gt'][0]}")
    if "size_lt" in rules:
        parts.append(f"fewer than {rules['size_lt'][0]}")
    return ", ".join(parts) + f" {type_name}"


def failure(kind: str, rules: dict, value) -> str:
    """The reason ``value`` (already of type ``kind``) fails ``rules``, '' if it passes."""
    if "one_of" in rules and value not in _choices(rules["one_of"]):
        return f"must be one of {', '.join(map(str, _choices(rules['one_of'])))}, got {value!r}"
    if not kind.endswith("_array"):
        bounds = _interval(rules)
        if not _inside(value, *bounds):
            return f"must be {SCALAR_TEXT[kind]} {interval_text(*bounds)}, got {value!r}"
        return _size_failure(rules, value, "characters") if kind == "string" else ""
    size = _size_failure(rules, value, "values")
    if size:
        return size
    bounds = _interval(rules, ELEMENT_BOUNDS)
    if not all(_inside(v, *bounds) for v in value):
        return f"must hold numbers {interval_text(*bounds)}, got {value!r}"
    if "subset_of" in rules:
        allowed = _choices(rules["subset_of"])
        unknown = [v for v in value if v not in allowed]
        if unknown:
            return f"has {unknown[0]!r}, not one of {', '.join(map(str, allowed))}"
    if "unique" in rules and len(set(value)) != len(value):
        return f"has duplicates: {value!r}"
    return ""


def _size_failure(rules: dict, value: Sequence, unit: str) -> str:
    n = len(value)
    unit = unit.removesuffix("s") if n == 1 else unit
    if "not_empty" in rules and n == 0:
        return "is empty"
    if "fixed_size" in rules and n != rules["fixed_size"][0]:
        return f"has {n} {unit}, expected {rules['fixed_size'][0]}"
    if "size_gt" in rules and not n > rules["size_gt"][0]:
        return f"has {n} {unit}, expected more than {rules['size_gt'][0]}"
    if "size_lt" in rules and not n < rules["size_lt"][0]:
        return f"has {n} {unit}, expected fewer than {rules['size_lt'][0]}"
    return ""

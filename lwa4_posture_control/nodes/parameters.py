"""A node's parameters on rclpy: its schema (``lwa4_posture_control.parameters``) declared with
fixed types, descriptions and read_only, and the start-up error rule.

``StartupError`` -> printed by ``run_node`` as ONE line
``<node>: error: parameter <name>: <reason>; accepted: <accepted>`` and exit code 2.
"""

from __future__ import annotations

from ..parameters import ParameterError, Schema, node_schema
from ..parameters.schema import one_line


class StartupError(ParameterError):
    """A bad start-up parameter. ``run_node`` prints ``line(node_name)`` and exits 2.

    Args:
        parameter: the parameter's name (dotted for nested keys).
        reason: what is wrong, e.g. ``"must be > 0, got -5.0"``.
        accepted: what would be accepted, e.g. ``"a finite number > 0 (type double)"``.
    """


def startup_error_from(exc: Exception, parameter: str | None = None,
                       accepted: str = "") -> StartupError:
    """A ``StartupError`` from a core exception (e.g. ``ControllerConfig.from_parameters``).

    The parameter name is ``parameter`` if given, else the exception's (a ``ParameterError``),
    else taken from a message of the form ``parameter <name>[:] <reason>``, else ``"?"``.
    """
    if isinstance(exc, ParameterError) and parameter in (None, exc.parameter):
        return StartupError(exc.parameter, exc.reason, accepted or exc.accepted)
    message = one_line(exc)
    words = message.split(" ", 2)
    if parameter is None and len(words) >= 2 and words[0] == "parameter":
        parameter = words[1].rstrip(":")
        message = words[2] if len(words) == 3 else "invalid"
    return StartupError(parameter or "?", message, accepted)


def _rclpy_type(kind: str):
    from rclpy.parameter import Parameter
    return {"bool": Parameter.Type.BOOL, "int": Parameter.Type.INTEGER,
            "double": Parameter.Type.DOUBLE, "string": Parameter.Type.STRING,
            "bool_array": Parameter.Type.BOOL_ARRAY, "int_array": Parameter.Type.INTEGER_ARRAY,
            "double_array": Parameter.Type.DOUBLE_ARRAY,
            "string_array": Parameter.Type.STRING_ARRAY}[kind]


def _refusal(node, spec, exc) -> str:
    """Why rclpy refused the override of ``spec``: the schema's own reason for its value (the
    words an offline file gets), else rclpy's."""
    override = getattr(node, "_parameter_overrides", {}).get(spec.name)
    if override is not None:
        try:
            spec.check(override.value)
        except ParameterError as error:
            return f"wrong type: {error.reason}"
    return f"wrong type ({one_line(exc)})"


def declare(node, schema: Schema | str) -> dict:
    """Declare every parameter of ``schema`` (a node's name: its packaged schema) on ``node``
    with its fixed type, description and read_only, and return the values given or defaulted,
    validated (``StartupError``). Optional parameters not given are absent from the result;
    overrides of names the node does not have get one warning."""
    from rcl_interfaces.msg import ParameterDescriptor
    if isinstance(schema, str):
        schema = node_schema(schema)
    values = {}
    for spec in schema.parameters.values():
        descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        # no default, or an empty list (no element type to infer): declared by type, unset
        initial = _rclpy_type(spec.type) if spec.optional or spec.default == [] else spec.default
        try:
            value = node.declare_parameter(spec.name, initial, descriptor).value
        except Exception as exc:  # InvalidParameterTypeException, a malformed override
            raise StartupError(spec.name, _refusal(node, spec, exc), spec.accepted) from None
        if value is not None:
            values[spec.name] = list(value) if not isinstance(value, (str, bool, int, float)) \
                else value
    unknown = sorted(name for name in getattr(node, "_parameter_overrides", {})
                     if not node.has_parameter(name))
    if unknown:   # a typo would otherwise leave the default in force without a word
        node.get_logger().warning(
            f"ignored: {', '.join(unknown)}: not parameters of {schema.node} "
            f"({schema.path.name}, docs/parameters.md)")
    try:
        return schema.validate(values)
    except ParameterError as exc:
        raise startup_error_from(exc) from None

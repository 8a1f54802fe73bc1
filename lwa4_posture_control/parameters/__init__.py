"""Node parameters, ROS-free: one schema per node (``config/<node>.parameters.yaml``, in
generate_parameter_library's format), its typing rule and validators, the ROS 2 parameter
files, and the docs generated from the schemas. The rclpy side is ``nodes/parameters.py``."""

from .overrides import flatten, load_ros_parameters
from .schema import ParameterError, ParameterSpec, Schema, load_schema, node_schema, parse_schema

__all__ = ["ParameterError", "ParameterSpec", "Schema", "flatten", "load_ros_parameters",
           "load_schema", "node_schema", "parse_schema"]

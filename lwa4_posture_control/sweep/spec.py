"""The scenario file of ``lwa4 sweep`` (docs/sweep.md), validated on load.

```yaml
duration: 6.0              # simulated seconds per scenario        (default 20)
rate: 1000.0               # control rate [Hz]                      (default 1000)
path_duration: 6.0         # one lap of the closed curve [s]        (default: params' or 20)
governor: off              # off | iso_ts_15066                     (default off)
objective_point: tip       # tip | contact                          (default tip)
params: pfl_scenario.yaml  # optional: posture_controller parameters (ros__parameters YAML, as
                           # `lwa4 experiment --params`; relative to this file), e.g. the
                           # trajectory; the keys above win over it (governor, objective_point:
                           # default from it)
objectives: [none, minimize_force]     # the first one is the reference of the comparison
robot: lwa4d               # optional: the arm, a packaged name or a robot description file
                           # (relative to this file; `lwa4 sweep --robot` wins; default lwa4d)
human:
  body_region: hands_fingers   # a region of the body model (config/body_model.yaml)
  x: [-0.9, -0.6, -0.3]    # person positions [m] in the robot's base frame; a number or a list
  y: [-0.3, 0.0, 0.3]
  z: 0.9
```

The scenarios are the cartesian product objectives × x × y × z, each with the shared
settings. The ``params`` file's parameters are part of the settings (``controller_params``,
their canonical JSON), so workers on other machines need not see the file and a changed file
is a changed sweep. A scenario's settings are one flat dict (the settings columns of the results); its
id is the first 16 hex digits of the sha256 of their canonical JSON (sorted keys, numbers as
floats), so it does not depend on the file's layout, order or number spelling. The robot is
a setting (``robot``: its name, or its file's absolute path) only when it is not the default
``lwa4d``, so the LWA4D's scenario ids are those of the files written before robots were
selectable.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..core.safety.body_model import load_body_model
from ..core.control.config import (CONTROLLER_NODE, OBJECTIVE_POINTS, ControllerConfig,
                                   load_ros_parameters)
from ..core.offline.experiment import controller_defaults
from ..core.robot.description import DEFAULT_ROBOT, load_robot
from ..core.safety.governor import GOVERNORS
from ..core.control.objectives import OBJECTIVES
from ..errors import InvalidInput

#: Shared numeric settings with their defaults (s, Hz, s).
NUMBER_DEFAULTS = {"duration": 20.0, "rate": 1000.0, "path_duration": 20.0}
#: Shared choices: accepted values (the core's names) and the ControllerConfig field that
#: gives the default (the packaged defaults or the ``params`` file: off, tip).
CHOICES = {"governor": (GOVERNORS, "speed_governor"),
           "objective_point": (OBJECTIVE_POINTS, "objective_point")}
TOP_LEVEL_KEYS = (*NUMBER_DEFAULTS, *CHOICES, "params", "objectives", "human", "robot")
HUMAN_KEYS = ("body_region", "x", "y", "z")
ID_HEX_DIGITS = 16


def canonical_json(settings: dict) -> str:
    """Sorted keys, no spaces, numbers as Python floats (repr round-trips exactly)."""
    return json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)


def scenario_id(settings: dict) -> str:
    """Stable id of one scenario: sha256 of its canonical settings, 16 hex digits."""
    return hashlib.sha256(canonical_json(settings).encode()).hexdigest()[:ID_HEX_DIGITS]


@dataclass(frozen=True)
class SweepSpec:
    """A validated scenario file: shared settings, objectives and the person grid [m]."""

    shared: dict          # duration, rate, path_duration, governor, objective_point, body_region
    objectives: tuple
    x: tuple
    y: tuple
    z: tuple

    def canonical(self) -> dict:
        """What ``spec.json`` stores and a rerun compares (plain JSON types)."""
        return {"shared": dict(sorted(self.shared.items())), "objectives": list(self.objectives),
                "human_x": list(self.x), "human_y": list(self.y), "human_z": list(self.z)}

    def scenarios(self) -> list[dict]:
        """The flat settings of every scenario, objectives outermost, then x, y, z."""
        return [{"objective": objective, "human_x": x, "human_y": y, "human_z": z, **self.shared}
                for objective, x, y, z in itertools.product(self.objectives, self.x, self.y, self.z)]


def read_yaml(path: Path, option: str = ""):
    """The parsed YAML document of ``path``; one ``InvalidInput`` line when it cannot be read
    (``option``, e.g. ``--scenarios``, leads that message) or is not YAML."""
    try:
        return yaml.safe_load(path.read_text())
    except OSError as exc:
        raise InvalidInput(f"{option + ' ' if option else ''}{path}: cannot read it: "
                           f"{exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f" (line {where.line + 1})" if where is not None else ""
        raise InvalidInput(f"{path}: not valid YAML{line}") from None


def load_spec(path: str | Path, robot: str | None = None) -> SweepSpec:
    """Read and validate a scenario file; every problem is one ``InvalidInput`` line.
    ``robot`` (``--robot``) replaces the file's ``robot``."""
    path = Path(path)
    doc = read_yaml(path, "--scenarios")
    if robot is not None and isinstance(doc, dict):
        doc = {**doc, "robot": str(Path(robot).resolve()) if Path(robot).suffix in (".yaml", ".yml")
               else robot}
    return parse_spec(doc, str(path), path.parent)


def parse_spec(doc, source: str = "scenario file", base_dir: str | Path = ".") -> SweepSpec:
    """Validate a parsed scenario document (see the module docstring for the format);
    ``params`` is found relative to ``base_dir`` (the scenario file's directory)."""
    if not isinstance(doc, dict):
        raise InvalidInput(f"{source}: expected a mapping with keys {', '.join(TOP_LEVEL_KEYS)}")
    _no_unknown_keys(doc, TOP_LEVEL_KEYS, source, "")
    params = _controller_params(doc.get("params"), Path(base_dir), source)
    robot_name = _robot_argument(doc.get("robot", DEFAULT_ROBOT), Path(base_dir), source)
    robot = load_robot(robot_name)
    controller = controller_defaults(robot, params)
    defaults = {**NUMBER_DEFAULTS,   # the lap time defaults to the configured trajectory's
                "path_duration": controller.trajectory.get("duration", NUMBER_DEFAULTS["path_duration"])}
    shared = {name: _positive_number(doc.get(name, default), f"{source}: {name}")
              for name, default in defaults.items()}
    shared["controller_params"] = canonical_json(params) if params else ""
    if robot_name != DEFAULT_ROBOT:
        shared["robot"] = robot_name
    for name, (accepted, field_name) in CHOICES.items():
        value = doc.get(name, getattr(controller, field_name))
        if value is False and "off" in accepted:   # YAML 1.1 reads a bare `off` as false
            value = "off"
        shared[name] = _choice(value, accepted, f"{source}: {name}")
    objectives = _objectives(doc.get("objectives"), source)
    human = doc.get("human")
    if not isinstance(human, dict):
        raise InvalidInput(f"{source}: human: expected a mapping with keys {', '.join(HUMAN_KEYS)}")
    _no_unknown_keys(human, HUMAN_KEYS, source, "human.")
    shared["body_region"] = _choice(human.get("body_region"),
                                    load_body_model(controller.body_model_file).names,
                                    f"{source}: human.body_region")
    axes = [_number_list(human.get(axis), f"{source}: human.{axis}") for axis in ("x", "y", "z")]
    return SweepSpec(shared, objectives, *axes)


def _controller_params(value, base_dir: Path, source: str) -> dict:
    """The flat posture_controller parameters of the ``params`` file ({} without one),
    validated by ``ControllerConfig.from_parameters``."""
    if value is None:
        return {}
    if not isinstance(value, str) or not value:
        raise InvalidInput(f"{source}: params: expected a file name, got {value!r}")
    path = Path(value) if Path(value).is_absolute() else base_dir / value
    try:
        params = load_ros_parameters(path, CONTROLLER_NODE)
        ControllerConfig.from_parameters(params)
    except OSError as exc:
        raise InvalidInput(f"{source}: params {path}: cannot read it: {exc.strerror or exc}") from None
    except yaml.YAMLError:
        raise InvalidInput(f"{source}: params {path}: not valid YAML") from None
    except InvalidInput as exc:
        raise InvalidInput(f"{source}: params {path}: {exc}") from None
    return params


def _robot_argument(value, base_dir: Path, source: str) -> str:
    """A packaged robot's name as it is, a robot file as its absolute path."""
    if not isinstance(value, str) or not value:
        raise InvalidInput(f"{source}: robot: expected a robot name or file, got {value!r}")
    path = Path(value)
    if path.suffix in (".yaml", ".yml"):
        return str(path if path.is_absolute() else (base_dir / path).resolve())
    return value


def _no_unknown_keys(mapping: dict, accepted, source: str, prefix: str) -> None:
    unknown = [str(key) for key in mapping if key not in accepted]
    if unknown:
        raise InvalidInput(f"{source}: unknown key {prefix}{unknown[0]}; accepted: "
                           f"{', '.join(prefix + key for key in accepted)}")


def _number(value, where: str) -> float:
    # YAML reads `true` as a bool, which Python counts as an int: refuse it explicitly.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidInput(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise InvalidInput(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _positive_number(value, where: str) -> float:
    number = _number(value, where)
    if number <= 0:
        raise InvalidInput(f"{where}: must be > 0, got {value!r}")
    return number


def _choice(value, accepted, where: str) -> str:
    if not isinstance(value, str) or value not in accepted:
        raise InvalidInput(f"{where}: unknown value {value!r}; accepted: {', '.join(accepted)}")
    return value


def _objectives(value, source: str) -> tuple:
    where = f"{source}: objectives"
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise InvalidInput(f"{where}: expected a non-empty list of {', '.join(OBJECTIVES)} "
                           "(empty grid)")
    names = tuple(_choice(name, tuple(OBJECTIVES), where) for name in value)
    if len(set(names)) != len(names):
        raise InvalidInput(f"{where}: an objective is listed twice: {list(names)}")
    return names


def _number_list(value, where: str) -> tuple:
    if value is None:
        raise InvalidInput(f"{where}: missing; give a number or a list of numbers [m]")
    values = value if isinstance(value, list) else [value]
    if not values:
        raise InvalidInput(f"{where}: empty list (empty grid); give at least one position [m]")
    numbers = tuple(_number(item, where) for item in values)
    if len(set(numbers)) != len(numbers):
        raise InvalidInput(f"{where}: a position is listed twice: {list(numbers)}")
    return numbers

"""A benchmark scenario file (config/pfl_bench/<name>.yaml), validated on load.

```yaml
robot: lwa4d                 # optional (default lwa4d): the arm the scenario is placed for, a
                             # packaged name or a robot description file (relative to this file)
description: two coworkers beside the ends of a wide swing
duration: 8.0                # simulated s of each run (longer than the governed lap)
params:                      # posture_controller parameters over the packaged defaults
  trajectory: {type: waypoints, waypoints: [...], waypoint_times: [...]}
person:
  points:                    # body points [m] in arm_base_link, each a sphere in a region
    - {name: left_face, region: face, radius: 0.08, position: [-0.5, -0.3, 0.73]}
  motion:                    # optional: every point moves by the same offset o(τ)
    direction: [0, 1, 0]     #   unit after normalisation
    amplitude: 0.28          #   A [m]
    start: 0.6               #   τ_0 [s]
    duration: 4.0            #   T_w [s]
```

Every run of the suite has the speed governor on (``speed_governor: iso_ts_15066``) unless it
is the ungoverned reference, and the objectives act at the contact points
(``objective_point: contact``). The person's motion is tied to the path time τ, not to the
clock: o(τ) = −A cos(2π clip((τ − τ_0)/T_w, 0, 1))·direction, so the person walks across the
cell and back once per lap in step with the task (at −A before τ_0 and after τ_0 + T_w). A
governed run that slows the path slows the person with it, so every objective, and the
oracle, sees the same person at the same point of the path.

Positions (the waypoints, the body points) are in the robot's base frame, so a scenario
belongs to one arm: its ``robot``. The packaged suites are ``config/pfl_bench/*.yaml`` (the
LWA4D's) and ``config/pfl_bench/<robot>/*.yaml`` for the other packaged arms
(``suite_directory``); ``load_suite(paths, robot)`` refuses a scenario placed for another arm.
The controller settings of a run are the robot's (its gains, ``controller_defaults``) with the
scenario's ``params`` over them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import resources
from ..errors import InvalidInput, ResourceNotFound
from ..core.control.config import ControllerConfig, flatten
from ..core.offline.experiment import controller_defaults
from ..core.robot.description import DEFAULT_ROBOT, load_robot, resolve
from ..core.safety.body_model import load_body_model
from ..core.safety.contact import BodyPoints
from ..sweep.spec import read_yaml

SUITE_DIR = "pfl_bench"
TOP_KEYS = ("description", "duration", "params", "person", "robot")
POINT_KEYS = ("name", "region", "radius", "position")
MOTION_KEYS = ("direction", "amplitude", "start", "duration")
#: settings every run of the suite shares (the ungoverned reference turns the governor off)
BENCH_PARAMS = {"speed_governor": "iso_ts_15066", "objective_point": "contact"}


@dataclass(frozen=True)
class PersonMotion:
    """o(τ) of the module docstring: direction (unit), amplitude A [m], τ_0 and T_w [s]."""

    direction: tuple
    amplitude: float
    start: float
    duration: float

    def offset(self, tau: float) -> np.ndarray:
        s = min(max((tau - self.start) / self.duration, 0.0), 1.0)
        return -self.amplitude * math.cos(2.0 * math.pi * s) * np.array(self.direction)


@dataclass(frozen=True)
class BenchScenario:
    """A validated scenario: name, description, run duration [s], the flat controller
    parameters (``params``), the body points and their optional motion."""

    name: str
    description: str
    duration: float
    params: dict
    names: tuple
    regions: tuple
    radii: tuple
    positions: tuple
    motion: PersonMotion | None = None
    robot: str = DEFAULT_ROBOT     # a packaged robot's name or a robot file's absolute path

    @property
    def q0(self) -> np.ndarray:
        """The robot's rest posture [rad]: every run and the oracle start there."""
        return np.array(robot_of(self.robot).q0)

    def model(self):
        """The robot's ``ArmModel`` (one per process and robot)."""
        return model_of(self.robot)

    def person_at(self, tau: float) -> BodyPoints:
        """The person's body points at path time τ [s]."""
        points = np.array(self.positions, dtype=float)
        if self.motion is not None:
            points = points + self.motion.offset(tau)
        return BodyPoints(points, self.radii, self.regions)

    def controller_config(self, objective: str, governed: bool = True) -> ControllerConfig:
        """The posture_controller settings of one run of this scenario."""
        params = {**self.params, **BENCH_PARAMS, "objective": objective}
        if not governed:
            params["speed_governor"] = "off"
        return controller_defaults(robot_of(self.robot), params)

    def as_dict(self) -> dict:
        """Plain data (what a Dask task carries; ``from_dict`` rebuilds it)."""
        motion = None if self.motion is None else vars(self.motion).copy()
        return {"name": self.name, "description": self.description, "duration": self.duration,
                "params": dict(self.params), "names": list(self.names), "regions": list(self.regions),
                "radii": list(self.radii), "positions": [list(p) for p in self.positions],
                "motion": motion, "robot": self.robot}

    @classmethod
    def from_dict(cls, data: dict) -> "BenchScenario":
        motion = data.get("motion")
        return cls(data["name"], data["description"], float(data["duration"]), dict(data["params"]),
                   tuple(data["names"]), tuple(data["regions"]), tuple(data["radii"]),
                   tuple(tuple(p) for p in data["positions"]),
                   None if motion is None else PersonMotion(tuple(motion["direction"]),
                                                            motion["amplitude"], motion["start"],
                                                            motion["duration"]),
                   data.get("robot", DEFAULT_ROBOT))


@functools.lru_cache(maxsize=4)
def robot_of(robot: str):
    """The robot description ``robot`` (a name or file; read once per process)."""
    return load_robot(robot, check=False)


@functools.lru_cache(maxsize=4)
def model_of(robot: str):
    """The ``ArmModel`` of ``robot`` (built once per process: building parses the URDF)."""
    return robot_of(robot).build_model()


def robot_argument(value, base_dir: Path, where: str) -> str:
    """A packaged robot's name as it is, a robot file as its absolute path (relative to
    ``base_dir``); refused with one line if it names no robot."""
    if not isinstance(value, str) or not value:
        raise InvalidInput(f"{where}: expected a robot name or file, got {value!r}")
    path = Path(value).expanduser()
    if path.suffix in (".yaml", ".yml"):
        value = str(path if path.is_absolute() else (base_dir / path).resolve())
    resolve(value)                        # RobotDescriptionError (one line) if unknown
    return value


def suite_directory(robot: str = DEFAULT_ROBOT) -> Path:
    """The packaged suite of ``robot``: config/pfl_bench/ (lwa4d) or config/pfl_bench/<name>/."""
    where = SUITE_DIR if robot == DEFAULT_ROBOT else f"{SUITE_DIR}/{robot}"
    try:
        if Path(robot).suffix in (".yaml", ".yml"):
            raise ResourceNotFound(robot)
        return resources.config_path(where)
    except ResourceNotFound:
        raise InvalidInput(f"no packaged pfl-bench suite for robot {robot} (config/{SUITE_DIR}/<robot>/): "
                           "give --scenarios with scenario files placed for it "
                           "(docs/posture-suite.md)") from None


def _number(value, where: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidInput(f"{where}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise InvalidInput(f"{where}: must be > 0, got {value!r}")
    return float(value)


def _keys(mapping, accepted, where: str) -> dict:
    if not isinstance(mapping, dict):
        raise InvalidInput(f"{where}: expected a mapping with keys {', '.join(accepted)}")
    unknown = [str(k) for k in mapping if k not in accepted]
    if unknown:
        raise InvalidInput(f"{where}: unknown key {unknown[0]}; accepted: {', '.join(accepted)}")
    return mapping


def _vector(value, where: str) -> tuple:
    if not isinstance(value, list) or len(value) != 3:
        raise InvalidInput(f"{where}: expected 3 numbers [m], got {value!r}")
    return tuple(_number(v, where) for v in value)


def parse_scenario(doc, name: str, source: str, base_dir: Path | None = None) -> BenchScenario:
    """Validate a parsed scenario document (module docstring); one ``InvalidInput`` line per
    problem. A robot file named in it is relative to ``base_dir`` (default: the cwd)."""
    doc = _keys(doc, TOP_KEYS, source)
    robot = robot_argument(doc.get("robot", DEFAULT_ROBOT), Path(base_dir or "."), f"{source}: robot")
    params = doc.get("params", {})
    if not isinstance(params, dict):
        raise InvalidInput(f"{source}: params: expected a mapping of posture_controller parameters")
    params = flatten(params)
    try:
        controller_defaults(robot_of(robot), {**params, **BENCH_PARAMS})
    except InvalidInput as exc:
        raise InvalidInput(f"{source}: params: {exc}") from None
    person = _keys(doc.get("person"), ("points", "motion"), f"{source}: person")
    points = person.get("points")
    if not isinstance(points, list) or not points:
        raise InvalidInput(f"{source}: person.points: expected a non-empty list of body points")
    known = load_body_model(controller_defaults(robot_of(robot), params).body_model_file).names
    names, regions, radii, positions = [], [], [], []
    for i, point in enumerate(points):
        where = f"{source}: person.points[{i}]"
        point = _keys(point, POINT_KEYS, where)
        region = point.get("region")
        if region not in known:
            raise InvalidInput(f"{where}: unknown body region {region!r}; accepted: {', '.join(known)}")
        names.append(str(point.get("name", f"point_{i}")))
        regions.append(region)
        radius = _number(point.get("radius"), f"{where}.radius")
        if radius < 0:
            raise InvalidInput(f"{where}.radius: must be >= 0 m, got {radius}")
        radii.append(radius)
        positions.append(_vector(point.get("position"), f"{where}.position"))
    motion = person.get("motion")
    if motion is not None:
        motion = _keys(motion, MOTION_KEYS, f"{source}: person.motion")
        direction = np.array(_vector(motion.get("direction"), f"{source}: person.motion.direction"))
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            raise InvalidInput(f"{source}: person.motion.direction: must be non-zero")
        motion = PersonMotion(tuple((direction / norm).tolist()),
                              _number(motion.get("amplitude"), f"{source}: person.motion.amplitude"),
                              _number(motion.get("start"), f"{source}: person.motion.start"),
                              _number(motion.get("duration"), f"{source}: person.motion.duration", True))
    BodyPoints(np.array(positions), radii, tuple(regions))   # the contact monitor's checks
    return BenchScenario(name, str(doc.get("description", "")),
                         _number(doc.get("duration"), f"{source}: duration", True), params,
                         tuple(names), tuple(regions), tuple(radii), tuple(positions), motion, robot)


def load_scenario(path: str | Path) -> BenchScenario:
    """Read and validate one scenario file; its name is the file's stem."""
    path = Path(path)
    return parse_scenario(read_yaml(path), path.stem, str(path), path.resolve().parent)


def load_suite(paths=None, robot: str | None = None) -> list[BenchScenario]:
    """The scenarios of ``paths`` (files or directories of *.yaml; default the packaged suite
    of ``robot``, ``suite_directory``), sorted by name within a directory. Every scenario must
    be placed for one arm: ``robot`` when it is given (``--robot``), else the first file's."""
    if robot is not None:
        robot = robot_argument(str(robot), Path.cwd(), "--robot")
    paths = [suite_directory(robot or DEFAULT_ROBOT)] if not paths else [Path(p) for p in paths]
    files = []
    for path in paths:
        files.extend(sorted(path.glob("*.yaml")) if path.is_dir() else [path])
    if not files:
        raise InvalidInput(f"no scenario files (*.yaml) in {', '.join(map(str, paths))}")
    scenarios = [load_scenario(f) for f in files]
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise InvalidInput(f"two scenario files have the same name: {names}")
    expected = robot or scenarios[0].robot
    for scenario, path in zip(scenarios, files):
        if resolve(scenario.robot) != resolve(expected):
            raise InvalidInput(f"{path}: placed for robot {scenario.robot} (its robot key, default "
                               f"{DEFAULT_ROBOT}), not {expected}: positions are in one arm's base "
                               "frame; run one arm per suite")
    return scenarios

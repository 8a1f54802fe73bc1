"""Robot description files: which arm, and everything that follows from it (DESIGN.md "Other arms").

A robot description is a YAML file ``config/robots/<name>.yaml`` (or any path) with:

    name: panda
    model: {package: example-robot-data, path: robots/panda_description/urdf/panda_collision.urdf}
        # or {file: my_arm.urdf}, relative to the YAML file; ``package_dirs`` (list, relative to
        # the YAML file) resolve ``package://`` paths of a file model
    base_frame, tip_frame: frames of the model (the base fixed to the world)
    joints: the controlled joints, in command order (= the model's kinematic order)
    locked_joints: {joint: value [rad or m]}   (grippers); every other joint must be controlled
    q0_deg: the rest posture [deg], one per controlled joint, within the limits
    limit_overrides: {joint: {lower, upper [rad], velocity [rad/s], effort [N·m], source: text}}
    collision_links: all | [link, ...]   (the links whose <collision> geometry the contact monitor uses)
    collision_meshes: as_is | convex_hull   (meshes as they are, or their convex hulls: at most
        the mesh's distance, a conservative and much cheaper contact evaluation)
    scene: {default_direction: [x, y, z], path_amplitudes: [a_x, a_y, a_z] [m],
            approach_point: [x, y, z] [m] (where the simulated person steps toward; the tip at q0),
            person: {center: [x, y], radii: [r_x, r_y], height: z} [m] (the simulated person's walk)
            with approach_phase (where on the lap the person steps toward approach_point)}
    controller: {posture_controller parameter: value}   (this arm's gains, over the package's;
        checked where the controller settings are built, ``core/offline/experiment.py``)

``load_robot(name_or_file)`` reads, resolves and validates one in a single place and refuses,
each with one line (``RobotDescriptionError``, an ``InvalidInput``: exit 2 from the CLIs), a
non-finite limit, an unknown or non-revolute controlled joint, a q0 outside the limits and a
base not fixed to the world. ``RobotDescription.build_model()`` gives the ``ArmModel`` (locked
joints removed with Pinocchio's ``buildReducedModel``, limits overridden), and
``node_parameters(node)`` the parameters each node takes for this arm.

Models from other packages (``model.package``): ``example-robot-data`` installs its files under
``<site-packages>/cmeel.prefix/share/example-robot-data``; the package's own files
(``lwa4_posture_control``) come from ``resources``. ``package://`` mesh paths resolve against
the share directory that holds the package.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ... import resources
from ...errors import InvalidInput, ModelError, ResourceNotFound

DEFAULT_ROBOT = "lwa4d"
ROBOTS_DIR = "robots"            # under config/
#: where a recorded /robot_description carries the description it was made from (an XML comment)
URDF_MARKER = "lwa4_posture_control robot:"
#: the extra that installs the models of other packages (setup.py)
INSTALL_HINTS = {"example-robot-data": "pip install .[robots]"}
_KEYS = {"name", "model", "base_frame", "tip_frame", "joints", "locked_joints", "q0_deg",
         "limit_overrides", "collision_links", "collision_meshes", "scene", "controller",
         "description"}
_REQUIRED = ("name", "model", "base_frame", "tip_frame", "joints", "q0_deg")
_LIMIT_KEYS = ("lower", "upper", "velocity", "effort")
_SCENE_KEYS = {"default_direction", "path_amplitudes", "approach_point", "person"}


def add_robot_argument(parser, default: str | None = DEFAULT_ROBOT, help_tail: str = "") -> None:
    """The ``--robot NAME|FILE`` option of the ``lwa4`` subcommands (argparse)."""
    names = ", ".join(robot_names()) or DEFAULT_ROBOT
    parser.add_argument("--robot", metavar="NAME|FILE", default=default,
                        help=f"the arm: a packaged robot ({names}) or a robot description file "
                             f"(docs/robots.md){help_tail} (default: {default or 'lwa4d'})")


class RobotDescriptionError(InvalidInput):
    """A robot description file that cannot be used; the message is one line naming the file."""


@dataclass(frozen=True)
class Scene:
    """Scene defaults relative to the arm, in its base frame [m]."""

    default_direction: tuple = (1.0, 0.0, 0.0)
    path_amplitudes: tuple = (0.08, 0.08, -0.04)
    approach_point: tuple | None = None
    person_center: tuple = (0.0, 0.0)
    person_radii: tuple = (1.2, 1.0)
    person_height: float = 0.9
    person_approach_phase: float = 0.5


@dataclass(frozen=True)
class RobotDescription:
    """A validated robot description (see the module docstring); ``source`` is its YAML file."""

    name: str
    source: Path
    model_file: Path
    package_dirs: tuple
    base_frame: str
    tip_frame: str
    joints: tuple
    locked_joints: dict
    q0: tuple                      # rad
    limit_overrides: dict
    collision_links: tuple | None  # None: every moving link
    convex_meshes: bool = False    # collision_meshes: convex_hull
    scene: Scene = field(default_factory=Scene)
    controller: dict = field(default_factory=dict)

    def build_model(self):
        """The ``ArmModel`` of this arm (``RobotDescriptionError`` if it does not fit the file)."""
        import pinocchio as pin
        from .model import ArmModel
        where = f"robot {self.name} ({self.source})"
        try:
            full = pin.buildModelFromUrdf(str(self.model_file))
        except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
            raise RobotDescriptionError(f"{where}: cannot load {self.model_file}: "
                                        f"{' '.join(str(exc).split())}") from None
        self._check_joints(full, where)
        model = self._locked(full, where)
        self._apply_limits(model, where)
        unknown = [link for link in self.collision_links or () if not model.existFrame(link)]
        if unknown:
            raise RobotDescriptionError(f"{where}: unknown collision links {', '.join(unknown)}")
        try:
            return ArmModel(self.model_file, self.base_frame, self.tip_frame,
                            pin_model=model if model is not full or self.limit_overrides else None,
                            package_dirs=self.package_dirs, collision_links=self.collision_links,
                            name=self.name, convex_meshes=self.convex_meshes)
        except ModelError as exc:
            raise RobotDescriptionError(f"{where}: {' '.join(str(exc).split())}") from None

    def _check_joints(self, full, where: str) -> None:
        """Every controlled joint known and revolute, every other joint locked."""
        names = [full.names[j] for j in range(1, full.njoints)]
        for name in list(self.joints) + list(self.locked_joints):
            if name not in names:
                raise RobotDescriptionError(f"{where}: unknown joint {name!r}; the model's joints: "
                                            f"{', '.join(names)}")
        for name in self.joints:
            joint = full.joints[full.getJointId(name)]
            if joint.nq != 1 or not joint.shortname().startswith("JointModelR"):
                raise RobotDescriptionError(f"{where}: controlled joint {name!r} is "
                                            f"{joint.shortname()}, not revolute")
        others = [n for n in names if n not in self.joints and n not in self.locked_joints]
        if others:
            raise RobotDescriptionError(f"{where}: joints {', '.join(others)} are neither in "
                                        "joints nor in locked_joints")

    def _locked(self, full, where: str):
        """The model with the locked joints held at their values (``buildReducedModel``), its
        joints in the order of ``joints``."""
        import pinocchio as pin
        model = full
        if self.locked_joints:
            q_ref = pin.neutral(full)
            for name, value in self.locked_joints.items():
                joint = full.joints[full.getJointId(name)]
                if joint.nq != 1:
                    raise RobotDescriptionError(f"{where}: locked joint {name!r} has {joint.nq} "
                                                "coordinates; only 1-DoF joints can be locked")
                q_ref[joint.idx_q] = value
            model = pin.buildReducedModel(full, [full.getJointId(n) for n in self.locked_joints],
                                          q_ref)
        order = [model.names[j] for j in range(1, model.njoints)]
        if order != list(self.joints):
            raise RobotDescriptionError(f"{where}: joints must be listed in the model's kinematic "
                                        f"order: {', '.join(order)}")
        return model

    def _apply_limits(self, model, where: str) -> None:
        """The overrides written into ``model``; then every limit finite and q0 within them."""
        limits = {"lower": model.lowerPositionLimit, "upper": model.upperPositionLimit,
                  "velocity": model.velocityLimit, "effort": model.effortLimit}
        for name, override in self.limit_overrides.items():
            i = model.joints[model.getJointId(name)].idx_q
            for key, target in limits.items():
                if key in override:
                    target[i] = override[key]
        for key, values in limits.items():
            for i, value in enumerate(values):
                if not math.isfinite(value) or (key in ("velocity", "effort") and value <= 0):
                    raise RobotDescriptionError(
                        f"{where}: joint {self.joints[i]} has {key} limit {value}: give a finite "
                        "one (> 0 for speed and effort) in limit_overrides with its source")
        lower, upper = limits["lower"], limits["upper"]
        outside = [f"{self.joints[i]} {math.degrees(q):.4g} deg not in "
                   f"[{math.degrees(lower[i]):.4g}, {math.degrees(upper[i]):.4g}]"
                   for i, q in enumerate(self.q0) if not lower[i] <= q <= upper[i]]
        if outside:
            raise RobotDescriptionError(f"{where}: q0 outside the joint limits: {'; '.join(outside)}")

    def to_text(self) -> str:
        """The description as one line of JSON in the file's own format (model path absolute):
        what a recorded run keeps (``from_text`` reads it back)."""
        s = self.scene
        return json.dumps({
            "name": self.name, "source": str(self.source),
            "model": {"file": str(self.model_file), "package_dirs": list(self.package_dirs)},
            "base_frame": self.base_frame, "tip_frame": self.tip_frame, "joints": list(self.joints),
            "locked_joints": self.locked_joints, "q0_deg": np.rad2deg(self.q0).tolist(),
            "limit_overrides": self.limit_overrides,
            "collision_links": "all" if self.collision_links is None else list(self.collision_links),
            "collision_meshes": "convex_hull" if self.convex_meshes else "as_is",
            "scene": {"default_direction": list(s.default_direction),
                      "path_amplitudes": list(s.path_amplitudes),
                      **({} if s.approach_point is None else {"approach_point": list(s.approach_point)}),
                      "person": {"center": list(s.person_center), "radii": list(s.person_radii),
                                 "height": s.person_height,
                                 "approach_phase": s.person_approach_phase}},
            "controller": self.controller})

    @property
    def argument(self) -> str:
        """What names this robot on a command line or as the nodes' ``robot`` parameter: its
        name when it is a packaged description, else its file."""
        try:
            if resolve(self.name) == self.source:
                return self.name
        except RobotDescriptionError:
            pass
        return str(self.source)

    def annotated_urdf(self) -> str:
        """The model file's URDF text with this description as an XML comment after the XML
        declaration (``URDF_MARKER``): what sim_arm publishes on /robot_description, so that a
        recorded run names its robot (``from_urdf``)."""
        text = self.model_file.read_text(errors="replace")
        comment = f"<!-- {URDF_MARKER} {self.to_text().replace('--', '- -')} -->\n"
        head, sep, rest = text.partition("?>")
        if sep and head.lstrip().startswith("<?xml"):
            return head + sep + "\n" + comment + rest.lstrip("\n")
        return comment + text

    def controller_parameters(self) -> dict:
        """Flat posture_controller parameters of this arm (over config/posture_controller.yaml)."""
        return {"default_direction": list(self.scene.default_direction),
                "trajectory.amplitudes": list(self.scene.path_amplitudes), **self.controller}

    def node_parameters(self, node: str) -> dict:
        """The parameters ``node`` takes for this arm (flat, ROS names): the ``robot`` itself, the
        joints, q0, frames, scene and gains. ``lwa4 demo`` and the launch file pass them."""
        robot = {"robot": str(self.source)}
        if node == "sim_arm":
            return {**robot, "joints": list(self.joints), "initial_positions": list(self.q0)}
        if node == "posture_controller":
            return {**robot, "joints": list(self.joints), **self.controller_parameters()}
        if node == "human_publisher":
            s = self.scene
            params = {"frame_id": self.base_frame, "center": list(s.person_center),
                      "radii": list(s.person_radii), "height": float(s.person_height),
                      "approach_phase": float(s.person_approach_phase)}
            if s.approach_point is not None:
                params["approach_point"] = list(s.approach_point)
            return params
        if node == "foxglove_server":
            return robot
        return {}


def from_urdf(text: str) -> RobotDescription | None:
    """The description a URDF text carries (``annotated_urdf``), or None if it has none or its
    model file is not on this machine."""
    start = text.find(f"<!-- {URDF_MARKER}")
    if start < 0:
        return None
    end = text.find("-->", start)
    try:
        doc = json.loads(text[start + len(URDF_MARKER) + 5:end])
        return parse(doc, Path(doc.pop("source")))
    except (ValueError, KeyError, TypeError, InvalidInput):
        return None


def robot_names() -> list[str]:
    """The names of the packaged robot descriptions (``config/robots/*.yaml``)."""
    try:
        directory = resources.config_path(ROBOTS_DIR)
    except ResourceNotFound:
        return []
    return sorted(p.stem for p in directory.glob("*.yaml"))


def resolve(robot: str | Path | None) -> Path:
    """The YAML file of ``robot``: a packaged name (``lwa4d``, ``panda``, ...) or a file path."""
    robot = DEFAULT_ROBOT if robot in (None, "") else str(robot)
    path = Path(robot).expanduser()
    if path.suffix in (".yaml", ".yml") or path.is_file():
        if not path.is_file():
            raise RobotDescriptionError(f"robot file not found: {path}")
        return path.resolve()
    try:
        return resources.config_path(f"{ROBOTS_DIR}/{robot}.yaml")
    except ResourceNotFound:
        raise RobotDescriptionError(f"unknown robot {robot!r}; accepted: {', '.join(robot_names())} "
                                    "or a robot description file (.yaml)") from None


def package_share(package: str) -> Path | None:
    """The share directory of ``package``'s data files, or None if it is not installed: a cmeel
    wheel's ``<site-packages>/cmeel.prefix/share/<package>``, ``<prefix>/share/<package>``, or the
    ament index."""
    candidates = [Path(entry) / "cmeel.prefix" / "share" / package for entry in sys.path if entry]
    candidates.append(Path(sys.prefix) / "share" / package)
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except Exception:   # ImportError without ROS; LookupError when not registered
        return None


def _model_file(spec, source: Path, name: str) -> tuple[Path, tuple]:
    """(model file, package dirs) of the ``model`` entry."""
    if not isinstance(spec, dict) or not ({"file"} <= set(spec) or {"package", "path"} <= set(spec)):
        raise RobotDescriptionError(f"{source}: model must be {{file: PATH}} or "
                                    "{package: NAME, path: PATH}")
    if "file" in spec:
        path = (source.parent / str(spec["file"])).resolve()
        dirs = tuple(str((source.parent / str(d)).resolve()) for d in spec.get("package_dirs", []))
    elif spec["package"] == resources.PACKAGE_NAME:
        try:
            path = resources._find(Path(str(spec["path"])))
        except ResourceNotFound as exc:
            raise RobotDescriptionError(f"{source}: {str(exc).splitlines()[0]}") from None
        dirs = ()
    else:
        package = str(spec["package"])
        share = package_share(package)
        if share is None:
            hint = INSTALL_HINTS.get(package, f"install {package}")
            raise RobotDescriptionError(f"robot {name} needs the package {package}, which is not "
                                        f"installed: {hint}")
        path = share / str(spec["path"])
        dirs = (str(share.parent),)
    if not path.is_file():
        raise RobotDescriptionError(f"{source}: model file not found: {path}")
    return path, dirs


def _vector(value, size: int | None, what: str, source: Path) -> tuple:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise RobotDescriptionError(f"{source}: {what} must be numbers, got {value!r}") from None
    if (size is not None and arr.size != size) or not np.isfinite(arr).all():
        count = f"{size} " if size is not None else ""
        raise RobotDescriptionError(f"{source}: {what} must be {count}finite numbers, got {value!r}")
    return tuple(arr.tolist())


def _scene(spec, source: Path) -> Scene:
    spec = spec or {}
    unknown = set(spec) - _SCENE_KEYS
    if unknown:
        raise RobotDescriptionError(f"{source}: unknown scene keys {sorted(unknown)}; accepted: "
                                    f"{sorted(_SCENE_KEYS)}")
    defaults = Scene()
    person = spec.get("person") or {}
    extra = set(person) - {"center", "radii", "height", "approach_phase"}
    if extra:
        raise RobotDescriptionError(f"{source}: unknown scene.person keys {sorted(extra)}")
    direction = _vector(spec.get("default_direction", defaults.default_direction), 3,
                        "scene.default_direction", source)
    if np.linalg.norm(direction) == 0:
        raise RobotDescriptionError(f"{source}: scene.default_direction must not be zero")
    approach = spec.get("approach_point")
    return Scene(direction,
                 _vector(spec.get("path_amplitudes", defaults.path_amplitudes), 3,
                         "scene.path_amplitudes", source),
                 None if approach is None else _vector(approach, 3, "scene.approach_point", source),
                 _vector(person.get("center", defaults.person_center), 2, "scene.person.center", source),
                 _vector(person.get("radii", defaults.person_radii), 2, "scene.person.radii", source),
                 _vector(person.get("height", defaults.person_height), 1, "scene.person.height",
                         source)[0],
                 _vector(person.get("approach_phase", defaults.person_approach_phase), 1,
                         "scene.person.approach_phase", source)[0])


def _flat(tree: dict) -> dict:
    """Nested parameter keys as ROS 2 names them: {'trajectory': {'duration': 10}} ->
    {'trajectory.duration': 10}."""
    items = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            items.update({f"{key}.{inner}": v for inner, v in _flat(value).items()})
        else:
            items[str(key)] = value
    return items


def parse(doc: dict, source: Path) -> RobotDescription:
    """A ``RobotDescription`` from the YAML mapping ``doc`` of ``source`` (not yet checked
    against the model: ``load_robot`` does that)."""
    if not isinstance(doc, dict):
        raise RobotDescriptionError(f"{source}: not a robot description (a YAML mapping)")
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise RobotDescriptionError(f"{source}: missing keys {', '.join(missing)}")
    unknown = set(doc) - _KEYS
    if unknown:
        raise RobotDescriptionError(f"{source}: unknown keys {sorted(unknown)}; accepted: {sorted(_KEYS)}")
    name = str(doc["name"])
    model_file, package_dirs = _model_file(doc["model"], source, name)
    joints = doc["joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise RobotDescriptionError(f"{source}: joints must be a list of joint names")
    locked = doc.get("locked_joints") or {}
    if not isinstance(locked, dict):
        raise RobotDescriptionError(f"{source}: locked_joints must map joint names to values")
    locked = {str(k): _vector(v, 1, f"locked_joints.{k}", source)[0] for k, v in locked.items()}
    q0 = tuple(np.deg2rad(_vector(doc["q0_deg"], len(joints), "q0_deg (one per joint)", source)).tolist())
    overrides = {}
    for joint, override in (doc.get("limit_overrides") or {}).items():
        if joint not in joints:
            raise RobotDescriptionError(f"{source}: limit_overrides: unknown joint {joint!r} "
                                        f"(not in joints)")
        if not isinstance(override, dict) or not str(override.get("source", "")).strip():
            raise RobotDescriptionError(f"{source}: limit_overrides.{joint} needs a source")
        bad = set(override) - set(_LIMIT_KEYS) - {"source"}
        if bad:
            raise RobotDescriptionError(f"{source}: limit_overrides.{joint}: unknown keys {sorted(bad)}")
        overrides[joint] = {k: float(override[k]) for k in _LIMIT_KEYS if k in override}
        overrides[joint]["source"] = str(override["source"])
    links = doc.get("collision_links", "all")
    if links != "all" and (not isinstance(links, list) or not all(isinstance(x, str) for x in links)):
        raise RobotDescriptionError(f"{source}: collision_links must be all or a list of link names")
    meshes = doc.get("collision_meshes", "as_is")
    if meshes not in ("as_is", "convex_hull"):
        raise RobotDescriptionError(f"{source}: collision_meshes must be as_is or convex_hull, "
                                    f"got {meshes!r}")
    controller = doc.get("controller") or {}
    if not isinstance(controller, dict):
        raise RobotDescriptionError(f"{source}: controller must map posture_controller parameters "
                                    "to values")
    return RobotDescription(name, source, model_file, package_dirs, str(doc["base_frame"]),
                            str(doc["tip_frame"]), tuple(joints), locked, q0, overrides,
                            None if links == "all" else tuple(links), meshes == "convex_hull",
                            _scene(doc.get("scene"), source), _flat(controller))


def load_robot(robot: str | Path | None = None, *, check: bool = True) -> RobotDescription:
    """Read and validate the robot description ``robot`` (a packaged name or a file; default
    ``lwa4d``). ``check`` also builds the model once (every refusal of the module docstring)."""
    source = resolve(robot)
    try:
        doc = yaml.safe_load(source.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise RobotDescriptionError(f"{source}: cannot read: {' '.join(str(exc).split())}") from None
    description = parse(doc, source)
    if check:
        description.build_model()
    return description

"""Controller configuration shared by the node and the offline experiment.

The defaults live in ``config/posture_controller.yaml`` (ros__parameters layout, nested keys
flattened with dots, as ROS 2 does); ``ControllerConfig.from_parameters`` validates a flat
dict of parameter values and builds the core objects from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

from ... import resources
from ...errors import InvalidInput
from .controller import COMPENSATIONS, Gains, PostureController, unit_direction
from ..safety.body_model import load_body_model
from ..safety.governor import GovernorSettings
from ..robot.limits import LimitSettings
from ..robot.model import ArmModel
from .objectives import make_objective
from ..numerics.pseudo_inverse import DampingSettings
from .trajectory import Trajectory, make_trajectory

CONTROLLER_NODE = "posture_controller"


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
            return flatten(doc[key]["ros__parameters"])
    raise InvalidInput(f"{path} has no '{node}: ros__parameters:' section")


def default_controller_parameters() -> dict:
    """The packaged defaults of the posture_controller node."""
    return load_ros_parameters(resources.config_path("posture_controller.yaml"), CONTROLLER_NODE)


def _positive(params: dict, name: str, allow_zero: bool = False) -> float:
    value = params[name]
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"parameter {name} must be a number, got {value!r}") from None
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInput(f"parameter {name} must be a finite number {bound}, got {value!r}")
    return value


OBJECTIVE_POINTS = ("tip", "contact")


def _contact_parameters(params: dict) -> dict:
    """The contact-safety fields of ``ControllerConfig``, validated against the body model."""
    point = str(params.get("objective_point", "tip"))
    if point not in OBJECTIVE_POINTS:
        raise InvalidInput(f"parameter objective_point must be one of {', '.join(OBJECTIVE_POINTS)}, "
                           f"got {point!r}")
    body_model_file = str(params.get("body_model_file", ""))
    try:
        body_model = load_body_model(body_model_file)
    except InvalidInput as exc:
        raise InvalidInput(f"parameter body_model_file: {exc}") from None
    fields = {"objective_point": point, "body_model_file": body_model_file}
    region = str(params.get("human_body_region", "chest"))
    if region not in body_model.names:
        raise InvalidInput(f"parameter human_body_region: unknown body region {region!r}; "
                           f"accepted: {', '.join(body_model.names)}")
    fields["human_body_region"] = region
    for name, default in (("human_radius", 0.15), ("contact_blend_time", 0.1)):
        fields[name] = _positive({name: params.get(name, default)}, name, allow_zero=True)
    regions = params.get("body_point_regions", ControllerConfig.body_point_regions)
    radii = params.get("body_point_radii", ControllerConfig.body_point_radii)
    regions = (regions,) if isinstance(regions, str) else tuple(str(r) for r in regions)
    for r in regions:
        if r not in body_model.names:
            raise InvalidInput(f"parameter body_point_regions: unknown body region {r!r}; "
                               f"accepted: {', '.join(body_model.names)}")
    try:
        radii = tuple(float(r) for r in ((radii,) if np.isscalar(radii) else radii))
    except (TypeError, ValueError):
        raise InvalidInput(f"parameter body_point_radii must be numbers, got {radii!r}") from None
    if len(radii) != len(regions) or not all(np.isfinite(r) and r >= 0 for r in radii):
        raise InvalidInput(f"parameter body_point_radii must be {len(regions)} finite numbers >= 0 "
                           f"(one per body_point_regions entry), got {list(radii)}")
    fields["body_point_regions"], fields["body_point_radii"] = regions, radii
    return fields


def _governor_parameters(params: dict) -> dict:
    """The speed governor's fields of ``ControllerConfig`` (governor.py), validated there."""
    defaults = GovernorSettings()
    fields = {"speed_governor": str(params.get("speed_governor", defaults.mode))}
    for name in ("safety_factor", "pfl_distance", "stale_scaling"):
        value = params.get(name, getattr(defaults, name))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidInput(f"parameter {name} must be a number, got {value!r}")
        fields[name] = float(value)
    GovernorSettings(fields["speed_governor"], fields["safety_factor"], fields["pfl_distance"],
                     fields["stale_scaling"])
    return fields


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller settings (see config/posture_controller.yaml for units)."""

    objective: str = "minimize_force"
    compensation: str = "full"
    gains: Gains = field(default_factory=Gains)
    damping: DampingSettings = field(default_factory=DampingSettings)
    limits: LimitSettings = field(default_factory=LimitSettings)
    default_direction: tuple = (1.0, 0.0, 0.0)
    human_timeout: float = 0.5
    min_human_distance: float = 0.05
    direction_time_constant: float = 0.1
    trajectory_hold_error: float = 0.0
    trajectory: dict = field(default_factory=lambda: {"type": "closed_curve"})
    # --- contact safety (docs/contact-safety.md; core/safety/contact.py) ----------------------
    #: where the objective is evaluated: "tip" (the paper's, u toward the person) or
    #: "contact" (the closest point of the arm to the person, along u_c)
    objective_point: str = "tip"
    #: body region and sphere radius [m] of a /human/position point. Default chest, 0.15 m:
    #: a tracked person's single point is usually the torso centre (a skeleton tracker's
    #: chest/spine joint; human_publisher's point is the chest). One point cannot say which
    #: region would be hit: to judge the face or the hands, send /human/body_points.
    human_body_region: str = "chest"
    human_radius: float = 0.15
    #: one region and radius [m] per /human/body_points pose (default: human_publisher's
    #: head, chest, left hand, right hand)
    body_point_regions: tuple = ("skull_forehead", "chest", "hands_fingers", "hands_fingers")
    body_point_radii: tuple = (0.10, 0.15, 0.05, 0.05)
    #: the body model (ISO/TS 15066 Annex A regions); "" = the package's config/body_model.yaml
    body_model_file: str = ""
    #: s over which the contact objective's gradient is blended from the old to the new
    #: closest pair when it switches link or body point (bounds the torque step; 0: no blend)
    contact_blend_time: float = 0.1
    # --- speed governor (power and force limiting; core/safety/governor.py) ----------------------
    #: "off" (σ ≡ 1, the controller as without it) or "iso_ts_15066"
    speed_governor: str = "off"
    #: the predicted approach speed is kept ≤ safety_factor · v_max
    safety_factor: float = 0.8
    #: m; the governor acts while the nearest person point is this close to the arm
    pfl_distance: float = 0.3
    #: σ (at most) while the person input is stale after one was seen
    stale_scaling: float = 0.25

    @property
    def governor(self) -> GovernorSettings:
        return GovernorSettings(self.speed_governor, self.safety_factor, self.pfl_distance,
                                self.stale_scaling)

    @classmethod
    def from_parameters(cls, params: dict) -> "ControllerConfig":
        """Validate a flat parameter dict (missing keys take the packaged defaults)."""
        merged = {**default_controller_parameters(), **params}
        objective = str(merged["objective"])
        make_objective(objective)  # raises UnknownObjective with the accepted names
        compensation = str(merged["compensation"])
        if compensation not in COMPENSATIONS:
            raise InvalidInput(f"parameter compensation must be one of {', '.join(COMPENSATIONS)}, "
                               f"got {compensation!r}")
        gains = Gains(kp=_positive(merged, "kp"), kv=_positive(merged, "kv"),
                      kn=_positive(merged, "kn", allow_zero=True), k=_positive(merged, "k", allow_zero=True))
        damping = DampingSettings(_positive(merged, "damping_sigma_threshold", allow_zero=True),
                                  _positive(merged, "damping_lambda_max", allow_zero=True))
        try:
            direction = tuple(unit_direction(merged["default_direction"]).tolist())
        except InvalidInput as exc:
            raise InvalidInput(f"parameter default_direction: {exc}") from None
        limits = LimitSettings(_positive(merged, "joint_limit_margin", True),
                               _positive(merged, "joint_limit_gain", True),
                               _positive(merged, "speed_limit_fraction", True))
        trajectory = {k.split(".", 1)[1]: v for k, v in merged.items() if k.startswith("trajectory.")}
        return cls(objective, compensation, gains, damping, limits, direction,
                   _positive(merged, "human_timeout"), _positive(merged, "min_human_distance", True),
                   _positive(merged, "direction_time_constant", True),
                   _positive(merged, "trajectory_hold_error", True), trajectory,
                   **_contact_parameters(merged), **_governor_parameters(merged))

    def with_changes(self, **changes) -> "ControllerConfig":
        return replace(self, **changes)

    def make_controller(self, model: ArmModel) -> PostureController:
        return PostureController(model, self.objective, self.gains, self.compensation, self.damping,
                                 self.limits)

    def make_trajectory(self, start) -> Trajectory:
        """The configured trajectory starting at tip position ``start`` [m]."""
        spec = dict(self.trajectory)
        kind = str(spec.pop("type", "closed_curve"))
        known = {"amplitudes", "duration", "setpoint", "waypoints", "waypoint_times"}
        unknown = set(spec) - known
        if unknown:
            raise InvalidInput(f"unknown trajectory parameters {sorted(unknown)}; accepted: {sorted(known)}")
        return make_trajectory(kind, start, **spec)

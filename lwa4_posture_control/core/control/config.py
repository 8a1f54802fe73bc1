"""Controller configuration shared by the node and the offline experiment.

Every parameter is defined once, in the node's schema ``config/posture_controller.parameters.yaml``
(``lwa4_posture_control.parameters``): ``ControllerConfig.from_parameters`` checks a flat dict
of parameter values (nested keys flattened with dots, as ROS 2 does) against it, as the node's
declared parameters are, then makes the checks that need the body model or a registry, and
builds the core objects.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ...errors import InvalidInput
from ...parameters import flatten, load_ros_parameters, node_schema  # noqa: F401  (re-exported)
from .controller import COMPENSATIONS, Gains, PostureController, unit_direction  # noqa: F401
from ..safety.body_model import load_body_model
from ..safety.governor import GovernorSettings
from ..robot.limits import LimitSettings
from ..robot.model import ArmModel
from .objectives import make_objective
from ..numerics.pseudo_inverse import DampingSettings
from .trajectory import Trajectory, make_trajectory

CONTROLLER_NODE = "posture_controller"
OBJECTIVE_POINTS = ("tip", "contact")


def controller_schema():
    """The posture_controller node's parameter schema."""
    return node_schema(CONTROLLER_NODE)


def default_controller_parameters() -> dict:
    """The posture_controller node's defaults (each parameter's default_value in its schema)."""
    return controller_schema().defaults()


def _contact_parameters(params: dict) -> dict:
    """The contact-safety fields of ``ControllerConfig``, checked against the body model."""
    body_model_file = params["body_model_file"]
    try:
        body_model = load_body_model(body_model_file)
    except InvalidInput as exc:
        raise InvalidInput(f"parameter body_model_file: {exc}") from None
    region = params["human_body_region"]
    if region not in body_model.names:
        raise InvalidInput(f"parameter human_body_region: unknown body region {region!r}; "
                           f"accepted: {', '.join(body_model.names)}")
    regions, radii = tuple(params["body_point_regions"]), tuple(params["body_point_radii"])
    for r in regions:
        if r not in body_model.names:
            raise InvalidInput(f"parameter body_point_regions: unknown body region {r!r}; "
                               f"accepted: {', '.join(body_model.names)}")
    if len(radii) != len(regions):
        raise InvalidInput(f"parameter body_point_radii must be {len(regions)} finite numbers >= 0 "
                           f"(one per body_point_regions entry), got {list(radii)}")
    return {"objective_point": params["objective_point"], "body_model_file": body_model_file,
            "human_body_region": region, "human_radius": params["human_radius"],
            "body_point_regions": regions, "body_point_radii": radii,
            "contact_blend_time": params["contact_blend_time"]}


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller settings; the parameters' meaning and units are in the schema
    (config/posture_controller.parameters.yaml, docs/parameters.md). Made by
    ``from_parameters``."""

    objective: str
    compensation: str
    gains: Gains
    damping: DampingSettings
    limits: LimitSettings
    default_direction: tuple
    human_timeout: float
    min_human_distance: float
    direction_time_constant: float
    trajectory_hold_error: float
    #: the ``trajectory.*`` parameters without the prefix (``type``, ``amplitudes``, …)
    trajectory: dict
    # --- contact safety (core/safety/contact.py) ------------------------------------------
    objective_point: str
    #: a /human/position point is one sphere of this region and radius [m]; one point cannot
    #: say which region would be hit: to judge the face or the hands, send /human/body_points
    human_body_region: str
    human_radius: float
    body_point_regions: tuple
    body_point_radii: tuple
    body_model_file: str
    contact_blend_time: float
    # --- speed governor (power and force limiting; core/safety/governor.py) ---------------
    speed_governor: str
    safety_factor: float
    pfl_distance: float
    stale_scaling: float

    @property
    def governor(self) -> GovernorSettings:
        return GovernorSettings(self.speed_governor, self.safety_factor, self.pfl_distance,
                                self.stale_scaling)

    @classmethod
    def from_parameters(cls, params: dict) -> "ControllerConfig":
        """Validate a flat parameter dict against the schema (missing keys take its defaults;
        the typing rule and bounds as for the node's declared parameters), then the checks
        that need a registry or the body model. Raises ``InvalidInput`` (``ParameterError``,
        ``UnknownObjective``) naming the parameter."""
        make_objective(params.get("objective", controller_schema()["objective"].default))
        p = controller_schema().validate(params)   # the objective's registry speaks first
        gains = Gains(kp=p["kp"], kv=p["kv"], kn=p["kn"], k=p["k"])
        damping = DampingSettings(p["damping_sigma_threshold"], p["damping_lambda_max"])
        try:
            direction = tuple(unit_direction(p["default_direction"]).tolist())
        except InvalidInput as exc:
            raise InvalidInput(f"parameter default_direction: {exc}") from None
        limits = LimitSettings(p["joint_limit_margin"], p["joint_limit_gain"],
                               p["speed_limit_fraction"])
        governor = GovernorSettings(p["speed_governor"], p["safety_factor"], p["pfl_distance"],
                                    p["stale_scaling"])
        trajectory = {k.split(".", 1)[1]: v for k, v in p.items() if k.startswith("trajectory.")}
        return cls(p["objective"], p["compensation"], gains, damping, limits, direction,
                   p["human_timeout"], p["min_human_distance"], p["direction_time_constant"],
                   p["trajectory_hold_error"], trajectory, **_contact_parameters(p),
                   speed_governor=governor.mode, safety_factor=governor.safety_factor,
                   pfl_distance=governor.pfl_distance, stale_scaling=governor.stale_scaling)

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

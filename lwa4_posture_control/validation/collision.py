"""One simulated collision of the whole arm with a body part, and its converged peak force
(DESIGN.md "Validation against simulated collisions").

The arm starts at the first touch: joint positions q [rad] and velocities q̇ [rad/s], the
contact point p_c fixed in link ``link`` (``local_point`` [m] in its frame), the body part's
surface through p_c with unit normal n (world frame, arm → body). At every physics step
(between ``mj_step1`` and ``mj_step2``) the penetration x = nᵀ(p_c(t) − p_c(0)) − z(t) [m],
z the body part's displacement along n, gives the contact force F = k·x (x > 0; the body
region's k [N/m]), applied at p_c(t) on the arm (−F n) and on the body part (+F n) with
``mj_applyFT``. With ``sticking`` the skin does not slip: the tangential displacement of p_c
against the body part, s_t, adds a tangential force −k·s_t (tissue as stiff in shear as in
compression). The run ends when the contact opens (x ≤ 0 after the touch), one undamped
contact period ``period`` [s] after the largest force so far (the controller keeps the contact
closed, the force has passed its peak), or after ``window`` [s].

Controller ``off``: zero joint torque (the free arm of the ISO/TS 15066 model), gravity off.
Controller ``on``: the package's posture controller (``ControlSession``, its configured gains
and rate, 1 kHz by default) holds a straight tip path at the tip's starting velocity through
the contact (``HeldPath``), gravity on and compensated by the controller, torques held over
each control period (zero-order hold), clamped at the URDF effort limits as the drives do.

``converged_peak`` halves the physics step until the peak moves by less than
``tolerance`` (0.1 %) and reports the step it settled at. The peak between samples is taken
from the parabola through the largest sample and its neighbours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import mujoco
import numpy as np
import pinocchio as pin

from ..core.control.config import ControllerConfig
from ..core.control.session import ControlSession
from ..core.control.trajectory import Trajectory
from ..core.robot.model import ArmModel
from ..core.safety.body_model import BodyRegion
from ..errors import InvalidInput
from .mujoco_model import BODY_NAME, body_point, build_collision_model

CONTROLLERS = ("off", "on")
#: relative change of the peak between two step halvings below which it counts as converged
PEAK_TOLERANCE = 1e-3
FIRST_STEP = 1e-4          # s, the first physics step tried
MAX_HALVINGS = 5


@dataclass
class HeldPath(Trajectory):
    """x_d(t) = start + v t [m]: the tip's path held on at constant velocity v [m/s]."""

    start: np.ndarray
    velocity: np.ndarray
    duration: float = math.inf

    def sample(self, t):
        return self.start + self.velocity * t, self.velocity.copy(), np.zeros(3)


@dataclass(frozen=True)
class HeldPathConfig(ControllerConfig):
    """The controller's settings with its trajectory replaced by a ``HeldPath`` at
    ``tip_velocity`` [m/s] (base frame) from wherever the tip is when the session starts."""

    tip_velocity: tuple = (0.0, 0.0, 0.0)

    @classmethod
    def of(cls, config: ControllerConfig, tip_velocity) -> "HeldPathConfig":
        values = {f.name: getattr(config, f.name) for f in fields(ControllerConfig)}
        return cls(**values, tip_velocity=tuple(float(v) for v in tip_velocity))

    def make_trajectory(self, start) -> Trajectory:
        return HeldPath(np.array(start, dtype=float), np.array(self.tip_velocity))


@dataclass(frozen=True)
class Collision:
    """One collision (module docstring): state at first touch, contact point, body part."""

    q: tuple
    qd: tuple
    link: str
    local_point: tuple
    normal: tuple
    region: BodyRegion
    window: float
    period: float
    controller: str = "off"
    #: tip velocity [m/s, base frame] the controller's held path keeps (controller "on")
    tip_velocity: tuple = (0.0, 0.0, 0.0)
    #: posture_controller parameters over the packaged defaults (controller "on")
    parameters: tuple = ()
    rate: float = 1000.0
    body: str = "slide"
    sticking: bool = False
    armature: float = 0.0
    joint_damping: float = 0.0
    #: the body part's surface point [m, world] when the run starts before the touch (the
    #: governed approach, ``governed.py``); None: p_c at q, the first touch at t = 0
    touch_point: tuple | None = None
    #: a person point [m, base frame] offered to the controller at every cycle (None: none)
    human: tuple | None = None
    #: the controller's contact monitor with the controller-aware prediction (False: ISO only)
    monitor_correction: bool = True

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise InvalidInput(f"controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")


@dataclass
class SimulatedContact:
    """Peak contact force [N], contact duration [s] (the window if it never opened), the
    physics step [s], whether the contact opened, the largest |τ_i|/τ_max,i [1]; the time of
    the touch [s] and the controller's last ``Step`` before it (``touch_step``, controller on)."""

    peak_force: float
    duration: float
    timestep: float
    opened: bool
    effort_ratio: float = 0.0
    halvings: int = 0
    forces: np.ndarray = field(default=None, repr=False)
    touch_time: float = 0.0
    touch_step: object = field(default=None, repr=False)
    #: the first local maximum of the force [N] (the transient peak; ``peak_force`` is larger
    #: when the held path pushes on into the body part afterwards)
    first_peak_force: float = math.nan


class _Controlled:
    """The posture controller in the loop: ``torque(q, q̇, t)`` once per control period."""

    def __init__(self, arm: ArmModel, collision: Collision):
        base = ControllerConfig.from_parameters(dict(collision.parameters))
        self.session = ControlSession(arm, HeldPathConfig.of(base, collision.tip_velocity))
        if not collision.monitor_correction:
            self.session.contact_monitor.controlled = None
        self.human = None if collision.human is None else np.asarray(collision.human, dtype=float)
        self.last = None

    def torque(self, q, qd, t):
        self.last = self.session.step(q, qd, t, human=self.human)
        return self.last.output.tau


def _first_peak_of(forces: np.ndarray) -> float:
    falls = np.flatnonzero((forces[1:-1] >= forces[:-2]) & (forces[1:-1] > forces[2:]))
    return _peak_of(forces[:falls[0] + 3]) if falls.size else _peak_of(forces)


def _peak_of(forces: np.ndarray) -> float:
    i = int(np.argmax(forces))
    if 0 < i < len(forces) - 1:
        a, b, c = forces[i - 1], forces[i], forces[i + 1]
        curvature = a - 2.0 * b + c
        if curvature < 0.0:
            return float(b - 0.125 * (a - c) ** 2 / curvature)
    return float(forces[i])


def simulate(collision: Collision, timestep: float, arm: ArmModel | None = None,
             keep_forces: bool = False, stop_at_touch: bool = False,
             stop_at_monitor_touch: bool = False) -> SimulatedContact:
    """Run ``collision`` at physics step ``timestep`` [s] (a whole fraction of the control
    period when the controller is on); ``stop_at_touch``: return at the first touch;
    ``stop_at_monitor_touch``: at the first cycle whose contact monitor finds the person
    touched (distance 0), ``touch_step`` then holds that cycle."""
    arm = arm or ArmModel()
    n = arm.n
    c = collision
    normal = np.asarray(c.normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    local = np.asarray(c.local_point, dtype=float)
    controlled = c.controller == "on"
    # first touch: p_c at q; the MuJoCo world is the URDF root, as Pinocchio's
    data_pin = arm.model.createData()
    pin.forwardKinematics(arm.model, data_pin, np.asarray(c.q, dtype=float))
    p0 = data_pin.oMi[arm.model.getJointId(c.link.replace("_link", "_joint"))].act(local)
    if c.touch_point is not None:
        p0 = np.asarray(c.touch_point, dtype=float)
    model = build_collision_model(arm.urdf_path, contact_point=p0, normal=normal,
                                  body_mass=c.region.mass, timestep=timestep, gravity=controlled,
                                  body=c.body, armature=c.armature, joint_damping=c.joint_damping)
    data = mujoco.MjData(model)
    data.qpos[:n] = c.q
    data.qvel[:n] = c.qd
    mujoco.mj_forward(model, data)
    link_id, part_id = model.body(c.link).id, model.body(BODY_NAME).id
    part_origin = data.xpos[part_id].copy()
    p_start = p0
    substeps = 1
    controller = None
    if controlled:
        substeps = int(round(1.0 / (c.rate * timestep)))
        if substeps < 1 or abs(substeps * timestep * c.rate - 1.0) > 1e-9:
            raise InvalidInput(f"physics step {timestep} s must divide the control period {1 / c.rate} s")
        controller = _Controlled(arm, c)
    k = c.region.stiffness
    steps = int(math.ceil(c.window / timestep))
    forces = np.zeros(steps)
    tau = np.zeros(n)
    effort_ratio, opened, touched = 0.0, False, False
    zero3 = np.zeros(3)
    limits = arm.limits.effort
    last, peak_step, touch_step = 0, 0, 0
    period_steps = int(math.ceil(c.period / timestep))
    for step in range(steps):
        if controller is not None and step % substeps == 0:
            raw = controller.torque(data.qpos[:n].copy(), data.qvel[:n].copy(), step * timestep)
            if stop_at_monitor_touch and controller.last.contact is not None and (
                    controller.last.contact.distance <= 0.0):
                touch_step = last = step
                break
            effort_ratio = max(effort_ratio, float(np.max(np.abs(raw) / limits)))
            tau = np.clip(raw, -limits, limits)
        mujoco.mj_step1(model, data)
        p = body_point(model, data, link_id, local)
        body_shift = data.xpos[part_id] - part_origin
        relative = p - p_start - body_shift
        depth = float(normal @ relative)
        applied = data.qfrc_applied
        applied[:] = 0.0
        applied[:n] = tau
        last = step
        if depth > 0.0:
            if not touched:
                touched, touch_step, peak_step = True, step, step
                if stop_at_touch:
                    break
            force = k * depth * normal
            if c.sticking:
                force = force + k * (relative - depth * normal)
            forces[step] = k * depth
            if forces[step] > forces[peak_step]:
                peak_step = step
            elif step - peak_step > period_steps:
                break
            mujoco.mj_applyFT(model, data, -force, zero3, p, link_id, applied)
            mujoco.mj_applyFT(model, data, force, zero3, data.xpos[part_id], part_id, applied)
        elif touched:
            opened = True
            break
        mujoco.mj_step2(model, data)
    forces = forces[touch_step:last + 1]
    duration = (last + 1 - touch_step) * timestep
    return SimulatedContact(_peak_of(forces), duration, timestep, opened, effort_ratio,
                            forces=forces if keep_forces else None, touch_time=touch_step * timestep,
                            touch_step=None if controller is None else controller.last,
                            first_peak_force=_first_peak_of(forces))


def converged_peak(collision: Collision, arm: ArmModel | None = None,
                   first_step: float = FIRST_STEP, tolerance: float = PEAK_TOLERANCE,
                   max_halvings: int = MAX_HALVINGS) -> SimulatedContact:
    """``simulate`` with the step halved until the peak moves by < ``tolerance`` (relative);
    the finer run's result, with ``halvings`` done (``max_halvings`` reached: not converged,
    ``halvings`` = max_halvings + 1)."""
    arm = arm or ArmModel()
    previous = simulate(collision, first_step, arm)
    step = first_step
    for halving in range(1, max_halvings + 1):
        step *= 0.5
        result = simulate(collision, step, arm)
        if abs(result.peak_force - previous.peak_force) <= tolerance * max(abs(result.peak_force), 1e-12):
            result.halvings = halving
            return result
        previous = result
    previous.halvings = max_halvings + 1
    return previous

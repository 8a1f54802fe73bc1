"""The collisions to simulate: postures from real runs, every body region, every link, head-on
and oblique, approach speeds 0.05–0.5 m/s (docs/contact-validation.md).

Postures. ``real_run_postures`` runs the offline experiment (``core.offline.experiment``)
in ``REAL_RUNS``: the power-and-force-limiting scenario of ``config/pfl_scenario.yaml`` with
the governor (the face beside a shoulder swing) and the default closed curve with a person
in front; it keeps (q, q̇, run, person) of steps where the tip moves.

A case (``make_case``) at posture (q, q̇_run), link L, region, angle θ (0: head-on, 30:
oblique) and target approach speed v:
    - p_c: the closest point of link L to the run's person (the contact monitor's pair);
    - the motion: q̇ ∝ J⁺J q̇_run, the run's joint motion that moves the tip (the part the
      controller's tip path carries; the null-space part would be a transient of the
      self-motion controller); if it hardly moves p_c, J⁺J J_cᵀu_c (toward the person);
    - d = unit(J_c q̇), the contact point's direction of motion; the body part's normal is
      n = d (head-on) or n = cos θ d + sin θ t, t ⊥ d toward u_c (oblique);
    - q̇ scaled so that v_c = nᵀJ_c q̇ = v, at most to the URDF speed limits (links near the
      base cannot reach 0.05 m/s there: their rows say so in ``approach_speed`` and
      ``joint_speed_ratio``).
The prediction is the package's own: ``ContactMonitor.evaluate_at`` at p_c toward a body point
along n (m_R, v_c, the ISO/TS 15066 force), and for the controller the monitor's published
controller-aware force (frozen κ with the motion terms, ``core.safety.contact_motion``); the
frozen κ alone (``core.safety.controlled_contact``) is kept beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.control.config import ControllerConfig
from ..core.offline.experiment import ExperimentConfig, run_experiment, session_config
from ..core.robot.model import ArmModel
from ..core.safety.body_model import BodyModel, reduced_mass
from ..core.safety.contact import BodyPoints, ContactMonitor
from ..core.safety.contact_motion import (channel_terms, controlled_acceleration, drift_peak_force,
                                          free_arm_acceleration, motion_terms,
                                          moving_controlled_peak_force)
from ..core.safety.controlled_contact import (HORIZON_PERIODS, ControlledPrediction,
                                              channel_inverse_masses, controlled_peak_force)
from ..errors import InvalidInput
from .. import resources
from ..parameters import load_ros_parameters
from .collision import Collision

SPEED_RANGE = (0.05, 0.5)        # m/s, approach speeds drawn uniformly
OBLIQUE_DEG = (0.0, 30.0)
#: tip speeds [m/s] below which a run's step is not taken as a posture (the arm at rest)
MIN_TIP_SPEED = 0.02
#: body point radius [m] of the prediction's person (any > 0: only the direction counts)
PREDICTION_RADIUS = 0.05
#: posture_controller parameters of the controller in the loop: the package's gains, no
#: null-space objective (its gradient would add a null-space stiffness the prediction leaves
#: out, core/safety/controlled_contact.py)
CONTROLLER_PARAMETERS = (("objective", "none"),)


@dataclass(frozen=True)
class RealRun:
    """One offline experiment whose postures are sampled."""

    name: str
    params_file: str | None
    human: tuple
    body_region: str
    duration: float
    path_duration: float | None = None


REAL_RUNS = (
    RealRun("pfl_scenario", "pfl_scenario.yaml", (-0.45, -0.35, 0.73), "face", 6.0, 10.0),
    RealRun("closed_curve_person", None, (0.0, -0.5, 0.6), "chest", 6.0, None),
)


@dataclass(frozen=True)
class Posture:
    q: np.ndarray
    qd: np.ndarray
    run: str
    human: tuple
    radius: float
    time: float


def run_config(run: RealRun) -> ExperimentConfig:
    params = ({} if run.params_file is None else
              load_ros_parameters(resources.config_path(run.params_file), "posture_controller"))
    controller = ControllerConfig.from_parameters(params)
    return ExperimentConfig(controller=controller, duration=run.duration, human=run.human,
                            body_region=run.body_region, path_duration=run.path_duration)


def real_run_postures(arm: ArmModel, runs=REAL_RUNS) -> list[Posture]:
    """Every moving step of ``runs`` as a ``Posture`` (the logs' q, q̇, t)."""
    postures = []
    for run in runs:
        config = run_config(run)
        log = run_experiment(config, arm)
        radius = session_config(config).human_radius
        speed = np.linalg.norm(np.gradient(log["x"], log["t"], axis=0), axis=1)
        for k in np.flatnonzero(speed > MIN_TIP_SPEED):
            postures.append(Posture(log["q"][k], log["qd"][k], run.name, run.human, radius,
                                    float(log["t"][k])))
    if not postures:
        raise InvalidInput("the real runs gave no moving posture")
    return postures


def controller_gains(parameters: tuple = ()) -> tuple[float, float, float]:
    """(K_p [1/s²], K_v, K_N [1/s]) of the posture controller (the largest axis of each)."""
    gains = ControllerConfig.from_parameters(dict(parameters)).gains
    return float(np.max(gains.kp)), float(np.max(gains.kv)), float(np.max(gains.kn))


@dataclass
class Case:
    """A collision with the figures predicted for it and where it came from."""

    collision: Collision
    region: str
    link: str
    oblique_deg: float
    approach_speed: float
    reflected_mass: float
    predicted_force: float
    predicted_force_controlled: float
    joint_speed_ratio: float
    source: str
    case: str = "nominal"
    #: the prediction with the motion during the contact (core/safety/contact_motion.py):
    #: the drift b [m/s²] of the contact point and, controller off, the rate ȧ [1/(kg·s)]
    #: of its inverse reflected mass
    predicted_force_motion: float = math.nan
    drift: float = math.nan
    inverse_mass_rate: float = math.nan
    #: controller on: the frozen-posture κ·F_ISO (the monitor's prediction before the motion
    #: terms); ``predicted_force_controlled`` is the monitor's published one
    predicted_force_frozen: float = math.nan


def _row_space_motion(state, contact, qd_run):
    J = state.J
    projector = np.linalg.pinv(J) @ J
    qd = projector @ qd_run
    if np.linalg.norm(contact.jacobian @ qd) < 1e-3 * max(np.linalg.norm(qd), 1e-9):
        qd = projector @ (contact.jacobian.T @ contact.direction)
    return qd


def make_case(arm: ArmModel, monitor: ContactMonitor, body_model: BodyModel, posture: Posture,
              link_index: int, region_name: str, oblique_deg: float, speed: float,
              controller: str = "off", parameters: tuple = (), **stress) -> Case | None:
    """The case of the module docstring (None when link ``link_index`` cannot move toward
    anything at this posture)."""
    region = body_model.region(region_name)
    state = arm.state(posture.q, np.zeros(arm.n))
    person = BodyPoints.single(posture.human, posture.radius, region_name)
    monitor.evaluate(state, person)
    pair = monitor.pair_contact(state, link_index, 0)
    qd = _row_space_motion(state, pair, np.asarray(posture.qd, dtype=float))
    motion = pair.jacobian @ qd
    if np.linalg.norm(motion) < 1e-9:
        return None
    d = motion / np.linalg.norm(motion)
    theta = math.radians(oblique_deg)
    side = pair.direction - (pair.direction @ d) * d
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(d, (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 else (0.0, 1.0, 0.0))
    side /= np.linalg.norm(side)
    normal = math.cos(theta) * d + math.sin(theta) * side
    speed_per_unit = float(normal @ motion)
    limit_ratio = float(np.max(np.abs(qd) / arm.limits.velocity))
    reachable = speed_per_unit / limit_ratio
    target = min(speed, reachable)
    qd = qd * (target / speed_per_unit)
    moving = arm.state(posture.q, qd)
    centre = pair.contact_point + normal * PREDICTION_RADIUS
    prediction = monitor.evaluate_at(moving, link_index, pair.local_point,
                                     BodyPoints.single(centre, PREDICTION_RADIUS, region_name), 0)
    m_R, v_c = prediction.reflected_mass, prediction.approach_speed
    iso = prediction.predicted_force
    controlled = frozen = iso
    if controller == "on" and v_c > 0.0:
        a_r, a_n = channel_inverse_masses(moving.J, prediction.jacobian, normal, moving.M_inv)
        frozen = max(iso, controlled_peak_force(a_r, a_n, region.mass, region.stiffness,
                                                *controller_gains(parameters), v_c))
        controlled = _monitor_prediction(monitor, moving, link_index, pair.local_point, centre,
                                         region_name, parameters)
    link_name = arm.model.names[prediction.joint_id].replace("_joint", "_link")
    world_normal = arm._R_base @ normal
    motion, drift, a_rate = _motion_prediction(arm, posture.q, qd, prediction, pair.local_point,
                                               world_normal, region, m_R, v_c, controller,
                                               parameters)
    mu = reduced_mass(m_R, region.mass)
    period = 2.0 * math.pi * math.sqrt(mu / region.stiffness)
    window = 1.1 * HORIZON_PERIODS * period
    collision = Collision(tuple(posture.q), tuple(qd), link_name, tuple(pair.local_point),
                          tuple(world_normal), region, window, period, controller,
                          tuple(moving.J @ qd), tuple(parameters), **stress)
    return Case(collision, region_name, monitor.link_names[link_index], float(oblique_deg), v_c,
                m_R, iso, controlled, float(np.max(np.abs(qd) / arm.limits.velocity)),
                f"{posture.run}@{posture.time:.3f}s", predicted_force_motion=motion, drift=drift,
                inverse_mass_rate=a_rate, predicted_force_frozen=frozen)


def _monitor_prediction(monitor, state, link_index, local_point, centre, region_name, parameters):
    """The contact monitor's published ``predicted_force_controlled`` [N] at the case's point
    with the controller's gains (the motion terms included, ``contact_motion.motion_factors``)."""
    kp, kv, kn = controller_gains(parameters)
    monitor.controlled = ControlledPrediction(kp, kv, kn, distance=math.inf)
    try:
        return monitor.evaluate_at(state, link_index, local_point, BodyPoints.single(
            centre, PREDICTION_RADIUS, region_name), 0).predicted_force_controlled
    finally:
        monitor.controlled = None


def _motion_prediction(arm, q, qd, prediction, local_point, world_normal, region, m_R, v_c,
                       controller, parameters):
    """(F_motion [N], b [m/s²], ȧ [1/(kg·s)]) of ``core.safety.contact_motion`` at the first
    touch: the free arm with its drift and inverse-mass rate (controller off), or the
    controlled contact with the drift of the controller's zero-error acceleration and the
    channel inverse masses' rates (controller on)."""
    model, data = arm.model, arm.model.createData()
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    if controller == "on":
        kp, kv, kn = controller_gains(parameters)
        qdd = controlled_acceleration(model, data, q, qd, arm.tip_frame_id, kn)
    else:
        qdd = free_arm_acceleration(model, data, q, qd)
    _, b, _, a_rate = motion_terms(model, data, q, qd, qdd, prediction.joint_id, local_point,
                                   world_normal)
    if not v_c > 0.0:
        return 0.0, b, a_rate
    if controller == "on":
        channels = channel_terms(model, data, q, qd, arm.tip_frame_id, prediction.joint_id,
                                 local_point, world_normal)
        return moving_controlled_peak_force(*channels, region.mass, region.stiffness, kp, kv, kn,
                                            v_c, b), b, a_rate
    return drift_peak_force(m_R, region.mass, region.stiffness, v_c, b, a_rate), b, a_rate


def sample_cases(arm: ArmModel, body_model: BodyModel, postures, count: int, controller: str,
                 seed: int = 0, parameters: tuple = CONTROLLER_PARAMETERS) -> list[Case]:
    """``count`` cases: region, link and angle cycle so that every combination comes before
    any repeats; posture and speed drawn at random (seeded)."""
    rng = np.random.default_rng(seed)
    monitor = ContactMonitor(arm, body_model)
    regions, links = body_model.names, range(len(monitor.link_names))
    combos = [(r, l, a) for a in OBLIQUE_DEG for l in links for r in regions]
    order = rng.permutation(len(combos))
    cases = []
    attempts = 0
    while len(cases) < count and attempts < 20 * count:
        region, link, angle = combos[order[attempts % len(combos)]]
        attempts += 1
        posture = postures[int(rng.integers(len(postures)))]
        speed = float(rng.uniform(*SPEED_RANGE))
        case = make_case(arm, monitor, body_model, posture, link, region, angle, speed, controller,
                         parameters)
        if case is not None:
            cases.append(case)
    return cases

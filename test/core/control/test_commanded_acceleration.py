"""The monitor's motion terms take the session's commanded tip acceleration ẍ_d (the second
difference of the last three x_d, contact_motion.commanded_acceleration; ``ContactMonitor.command``):
the contact point's drift b = u_cᵀ(J_c q̈₀ + J̇_c q̇), q̈₀ = J⁺(ẍ_d − J̇q̇) − K_N N q̇, against
central differences of the simulated closed loop (objective ``none``, the point held in its
link, u_c fixed), on a lap fast enough that the path's own acceleration matters; and, with
the governor, against the ẍ_d = σ²x″ + σ̇x′ it commanded."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.core.safety.contact import BodyPoints, Contact
from lwa4_posture_control.core.safety.contact_motion import motion_inputs

DT = 1e-3
PARAMETERS = {"objective": "none", "trajectory.duration": 2.0, "pfl_distance": 0.3}


def _face(model, q0):
    """A face 0.2 m beside the rest tip: the arm's closest pair stays within pfl_distance."""
    return BodyPoints.single(model.tip_position(q0) + np.array([0.0, 0.2, 0.0]), 0.08, "face")


def _kept(contact):
    """A copy of ``contact``'s numbers."""
    return Contact(contact.packed.copy(), contact.link_name, contact.region,
                   contact.controlled_factor)


def _drift(session, state, contact, tip_acceleration):
    """b [m/s²] of the monitor's kernel at ``contact`` with the commanded ẍ_d."""
    model = session.model.model
    C = pin.computeCoriolisMatrix(model, model.createData(), state.q, state.qd)
    J_c, J_c_rate = (np.ascontiguousarray(a) for a in (contact.jacobian, contact.jacobian_rate))
    kn = float(np.max(session.controller.gains.kn))
    return motion_inputs(np.ascontiguousarray(state.J), np.ascontiguousarray(state.Jdot), J_c,
                         J_c_rate, np.array(contact.direction), np.ascontiguousarray(state.M_inv),
                         C + C.T, state.qd, np.asarray(tip_acceleration, dtype=float), kn)[3]


def test_drift_with_the_commanded_acceleration_is_the_closed_loops(model, q0):
    session = ControlSession(model, ControllerConfig.from_parameters(PARAMETERS))
    sim, face = ArmSimulator(model, q0), _face(model, q0)
    states, samples = [], {}
    for k in range(500):
        step = session.step(sim.q, sim.qd, k * DT, body_points=face if k == 0 else None)
        states.append((sim.q.copy(), sim.qd.copy()))
        if k >= 50 and k % 25 == 0:
            assert step.contact.distance <= PARAMETERS["pfl_distance"], k
            samples[k] = (step.state, _kept(step.contact),
                          session.contact_monitor.tip_acceleration.copy())
        sim.step(step.output.tau, DT)
    errors, errors_without, accelerations = [], [], []
    for k, (state, contact, commanded) in samples.items():
        u, joint, local = contact.direction, contact.joint_id, contact.local_point

        def speed(j):
            q, qd = states[j]
            return float(u @ session.contact_monitor.point_jacobian(q, joint, local)[1] @ qd)
        measured = (speed(k + 1) - speed(k - 1)) / (2 * DT)
        errors.append(_drift(session, state, contact, commanded) - measured)
        errors_without.append(_drift(session, state, contact, np.zeros(3)) - measured)
        accelerations.append(np.linalg.norm(commanded))
    errors, errors_without = np.abs(errors), np.abs(errors_without)
    assert np.median(accelerations) > 0.5, accelerations    # the path does accelerate
    # [m/s²]: the finite differences and the tracking error (~3e-4), and ẍ_d one cycle old
    # (the second difference's middle sample: the path's jerk · 1 ms, up to ~6e-3 here)
    assert errors.max() < 1e-2, errors
    assert np.median(errors_without) > 30 * errors.max(), (errors_without, errors)


def test_governed_estimate_is_the_last_commanded_acceleration_up_to_one_rate_step(model, q0):
    """With the governor, the second difference of the last three x_d is the ẍ_d = σ²x″ + σ̇x′
    the governor commanded one cycle before, up to half a step of σ̇ (|Δσ̇| ≤ σ̈_max·dt) and
    the path's own change over the cycle."""
    config = ControllerConfig.from_parameters({**PARAMETERS, "speed_governor": "iso_ts_15066"})
    session = ControlSession(model, config)
    sim, face = ArmSimulator(model, q0), _face(model, q0)
    limit = session.governor.path.acceleration_limit
    slowed, before, errors = 0, None, []
    for k in range(400):
        step = session.step(sim.q, sim.qd, k * DT, body_points=face if k == 0 else None)
        estimate = session.contact_monitor.tip_acceleration.copy()
        governor = step.governor
        _, x_prime, x_second = session.trajectory.sample(step.path_time)
        commanded = (governor.speed_scaling ** 2 * x_second
                     + governor.speed_scaling_rate * x_prime)
        if k >= 2:
            bound = 0.5 * limit * DT * np.linalg.norm(x_prime) + 0.05 * np.linalg.norm(before)
            errors.append(np.linalg.norm(estimate - before) / bound)
        before = commanded
        slowed += governor.speed_scaling < 1.0
        sim.step(step.output.tau, DT)
    assert slowed > 50 and max(errors) <= 1.0, (slowed, max(errors))

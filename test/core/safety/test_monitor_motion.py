"""The contact monitor's prediction with the motion terms (core/safety/contact_motion.py
``motion_factors``, in the contact kernel) against independent computations: the drift in
the propagator against the closed form of the forced system, the midpoint masses against the
free arm's first-order closed form, the monitor's inputs (b, ȧ_r, ȧ_n) against the
Pinocchio-based ``motion_terms``/``channel_terms`` (themselves checked against finite
differences in test_contact_motion.py), and the monitor's published force against the
validated RK4 prediction ``moving_controlled_peak_force``."""

import math

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.safety.body_model import load_body_model, predicted_force
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.safety.contact_motion import (
    channel_terms, controlled_acceleration, drift_controlled_peak_force, drift_peak_force,
    motion_factors, motion_inputs, motion_terms, moving_controlled_peak_force)
from lwa4_posture_control.core.safety.controlled_contact import (
    ControlledPrediction, channel_kernel, controlled_factor_kernel, controlled_peak_force,
    one_dimensional_peak_force, peak_kernel, propagated_peak_force)

from test_controlled_contact import ode_peak  # noqa: E402  (the same directory)

GAINS = (400.0, 40.0, 50.0)
Q = np.radians([20.0, -40.0, 15.0, -60.0, 30.0, -35.0, 10.0])
QD = np.array([0.10, -0.20, 0.30, 0.40, -0.40, 1.20, -1.20])


@pytest.fixture(scope="module")
def arm():
    return ArmModel()


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.mark.parametrize("a_r, a_n, region, v, b", [
    (1 / 3.0, 0.0, "chest", 0.1, 0.5), (0.2, 0.15, "abdomen", 0.02, 1.5),
    (0.05, 0.02, "thighs_knees", 0.01, -0.3), (2.0, 0.0, "hands_fingers", 0.3, 4.0),
    (0.02, 0.01, "back_shoulders", 0.004, 0.8)])
def test_drift_in_the_propagator_is_the_forced_closed_form(a_r, a_n, region, v, b, body):
    r = body.region(region)
    omega = math.sqrt(r.stiffness * (1.0 / r.mass + a_r + a_n))
    peak = peak_kernel(a_r, a_n, r.mass, r.stiffness, *GAINS, b / (omega * v))[0]
    reference = drift_controlled_peak_force(a_r, a_n, r.mass, r.stiffness, *GAINS, v, b)
    assert r.stiffness * peak * v / omega == pytest.approx(reference, rel=1e-9)
    assert propagated_peak_force(a_r, a_n, r.mass, r.stiffness, *GAINS, v, b) == pytest.approx(
        reference, rel=1e-9)
    # no drift: the κ kernel, bit for bit
    assert peak_kernel(a_r, a_n, r.mass, r.stiffness, *GAINS, 0.0)[0] == controlled_factor_kernel(
        a_r, a_n, r.mass, r.stiffness, *GAINS)


def test_closed_form_without_null_space_damping_falls_back_to_the_propagator(body):
    """K_N = 0 with a_n = 0 (allowed by the schema) makes A defective; the reference gives the
    propagator's number, checked against an ODE integration."""
    for region in ("chest", "face", "hands_fingers"):
        r = body.region(region)
        for m_R in (0.5, 2.0, 10.0):
            got = controlled_peak_force(1.0 / m_R, 0.0, r.mass, r.stiffness, 400.0, 40.0, 0.0, 0.2)
            assert got == pytest.approx(ode_peak(1.0 / m_R, 0.0, r.mass, r.stiffness, 400.0, 40.0,
                                                 0.0, 0.2), rel=1e-6)
            assert one_dimensional_peak_force(m_R, r.mass, r.stiffness, 400.0, 40.0, 0.2) == got
            forced = drift_controlled_peak_force(1.0 / m_R, 0.0, r.mass, r.stiffness, 400.0, 40.0,
                                                 0.0, 0.2, 0.5)
            assert math.isfinite(forced) and forced > got


def _inputs(arm, q, qd, joint_id, local, u, tip_acceleration=(0.0, 0.0, 0.0)):
    """The kernel's inputs at a point of joint ``joint_id`` (base = world here), up to the
    commanded tip acceleration ẍ_d [m/s²]."""
    model, data = arm.model, arm.model.createData()
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    from lwa4_posture_control.core.safety.contact_motion import point_jacobian_and_rate
    _, J_c, J_c_rate = point_jacobian_and_rate(model, data, joint_id, local)
    state = arm.state(q, qd)
    C = pin.computeCoriolisMatrix(model, data, q, qd)
    return (np.ascontiguousarray(state.J), np.ascontiguousarray(state.Jdot), J_c, J_c_rate, u,
            np.ascontiguousarray(state.M_inv), C + C.T, np.asarray(qd, dtype=float),
            np.array(tip_acceleration, dtype=float))


@pytest.mark.parametrize("joint, tip_acceleration", [(2, (0.0, 0.0, 0.0)), (4, (0.0, 0.0, 0.0)),
                                                     (6, (0.0, 0.0, 0.0)), (4, (1.5, -0.8, 2.0)),
                                                     (6, (-3.0, 0.5, 0.0))])
def test_monitor_inputs_match_the_validated_terms(arm, joint, tip_acceleration):
    """b with the commanded ẍ_d in q̈₀ = J⁺(ẍ_d − J̇q̇) − K_N N q̇ (numpy's pinv, Pinocchio's
    frame Jacobians), and the channel rates, against ``contact_motion``'s validated terms."""
    u = np.array([0.3, -0.5, 0.8])
    u /= np.linalg.norm(u)
    local = np.array([0.02, -0.03, 0.05])
    args = _inputs(arm, Q, QD, joint, local, u, tip_acceleration)
    ok, a_r_rate, a_n_rate, b = motion_inputs(*args, GAINS[2])
    model, data = arm.model, arm.model.createData()
    qdd = controlled_acceleration(model, data, Q, QD, arm.tip_frame_id, GAINS[2], tip_acceleration)
    _, b_ref, _, _ = motion_terms(model, data, Q, QD, qdd, joint, local, u)
    _, _, r_ref, n_ref = channel_terms(model, data, Q, QD, arm.tip_frame_id, joint, local, u)
    assert ok
    assert b == pytest.approx(b_ref, rel=1e-9, abs=1e-12)
    assert a_r_rate == pytest.approx(r_ref, rel=1e-8, abs=1e-12)
    assert a_n_rate == pytest.approx(n_ref, rel=1e-8, abs=1e-12)


@pytest.mark.parametrize("region, m_R, gamma", [("chest", 3.0, 0.05), ("abdomen", 20.0, -0.08),
                                                ("face", 1.0, 0.1)])
def test_midpoint_masses_are_the_free_arms_first_order(region, m_R, gamma, body):
    """Zero gains, no drift: the masses at half the peak time give F_ISO(1 − πγ/8) to first
    order in γ = ȧμ/ω (``drift_peak_force``), the error second order."""
    r = body.region(region)
    mu = 1.0 / (1.0 / m_R + 1.0 / r.mass)
    omega = math.sqrt(r.stiffness / mu)
    errors = []
    for scale in (1.0, 0.5):
        a_rate = gamma * scale * omega / mu
        tau = peak_kernel(1.0 / m_R, 0.0, r.mass, r.stiffness, 0.0, 0.0, 0.0, 0.0)[1]
        assert tau == pytest.approx(math.pi / 2, abs=2 * math.pi / 64)
        a_e = 1.0 / m_R + a_rate * 0.5 * (math.pi / 2) / omega
        midpoint = predicted_force(r, 1.0 / a_e, 1.0)
        errors.append(abs(midpoint / drift_peak_force(m_R, r.mass, r.stiffness, 1.0, 0.0, a_rate) - 1))
    assert errors[0] < 0.3 * gamma ** 2 + 1e-12
    assert errors[1] < 0.3 * errors[0] + 1e-12          # second order: a quarter when halved


def _case_grid(arm):
    """Contact points of several links, directions along their motion and across it."""
    rng = np.random.default_rng(3)
    for _ in range(12):
        q = Q + rng.uniform(-0.6, 0.6, arm.n)
        qd = rng.uniform(-1.0, 1.0, arm.n) * np.minimum(arm.limits.velocity, 1.5)
        yield q, qd, int(rng.integers(2, arm.n + 1)), rng.uniform(-0.04, 0.04, 3)


def test_monitor_force_is_the_validated_motion_prediction_and_never_below_kappa(arm, body):
    """The monitor's published force (``evaluate_at`` with the controller's gains) against the
    RK4 of the time-varying controlled contact with its drift (``moving_controlled_peak_force``,
    validated against ODEs and MuJoCo): within 2 %, and never below κ·F_ISO (conservative
    only); the limit factor is the force factor's at the permissible speed."""
    monitor = ContactMonitor(arm, body, ControlledPrediction(*GAINS, distance=0.5))
    model, data = arm.model, arm.model.createData()
    ratios, checked = [], 0
    for q, qd, joint_id, local in _case_grid(arm):
        state = arm.state(q, qd)
        pin.computeJointJacobians(model, data, q)
        point = data.oMi[joint_id].act(local)
        link = monitor._object_link[monitor._object_joint.index(joint_id)]
        for region, side in (("chest", (0.0, 0.0, 1.0)), ("abdomen", (0.6, 0.0, 0.8)),
                             ("face", (0.0, -0.8, 0.6))):
            person = BodyPoints.single(point + 0.25 * np.asarray(side), 0.05, region)  # 0.2 m away
            probe = monitor.evaluate_at(state, link, local, person, 0)
            assert probe.distance < 0.5
            u_world = arm._R_base @ probe.direction
            v_c = probe.approach_speed
            if not v_c > 1e-3:
                continue
            qdd = controlled_acceleration(model, data, q, qd, arm.tip_frame_id, GAINS[2])
            _, b, _, _ = motion_terms(model, data, q, qd, qdd, joint_id, local, u_world)
            channels = channel_terms(model, data, q, qd, arm.tip_frame_id, joint_id, local, u_world)
            r = body.region(region)
            reference = moving_controlled_peak_force(*channels, r.mass, r.stiffness, *GAINS, v_c, b)
            frozen = controlled_peak_force(channels[0], channels[1], r.mass, r.stiffness, *GAINS, v_c)
            published = probe.predicted_force_controlled
            assert published >= frozen * (1 - 1e-9)
            assert published >= probe.predicted_force * (1 - 1e-12)
            ratios.append(published / max(reference, frozen))
            checked += 1
    ratios = np.array(ratios)
    assert checked >= 12
    # the RK4 takes the masses linear in t, the monitor at t*/2: both first order in the rates
    assert ratios.min() > 0.98 and ratios.max() < 1.02, (ratios.min(), ratios.max())


def test_limit_factor_is_taken_at_the_permissible_speed(arm, body):
    r = body.region("abdomen")
    args = _inputs(arm, Q, QD, 4, np.array([0.0, 0.02, 0.03]), np.array([0.0, 0.6, 0.8]))
    v_max = 0.4
    slow_force, slow_limit = motion_factors(*args, r.mass, r.stiffness, *GAINS, 0.01, v_max, True)
    fast_force, fast_limit = motion_factors(*args, r.mass, r.stiffness, *GAINS, 5.0, v_max, True)
    assert fast_force == fast_limit            # above the permissible speed: the same evaluation
    at_limit = motion_factors(*args, r.mass, r.stiffness, *GAINS, v_max / slow_limit * 1.000001,
                              v_max, True)
    assert slow_limit == pytest.approx(at_limit[1], rel=1e-3)
    assert slow_force >= slow_limit >= 1.0


def test_the_limit_alone_is_the_same_limit_to_the_last_bit(arm, body):
    """``with_force`` False (the governor's rows): the limit factor of the full evaluation,
    bit for bit, at speeds below, at and above the permissible one; no force factor."""
    r = body.region("abdomen")
    args = _inputs(arm, Q, QD, 4, np.array([0.0, 0.02, 0.03]), np.array([0.0, 0.6, 0.8]))
    for v_c in (0.0, 0.01, 0.2, 5.0):
        force, limit = motion_factors(*args, r.mass, r.stiffness, *GAINS, v_c, 0.4, True)
        alone, limit_alone = motion_factors(*args, r.mass, r.stiffness, *GAINS, v_c, 0.4, False)
        assert limit_alone == limit and math.isnan(alone) and force >= limit >= 1.0, v_c


def test_missing_rates_never_make_the_prediction_smaller(arm, body):
    """Non-finite motion inputs (a broken Ṁ): the frozen-posture κ, never less."""
    r = body.region("chest")
    args = list(_inputs(arm, Q, QD, 5, np.array([0.0, 0.01, 0.02]), np.array([0.6, 0.0, 0.8])))
    args[6] = np.full_like(args[6], np.nan)
    force, limit = motion_factors(*args, r.mass, r.stiffness, *GAINS, 0.1, 0.5, True)
    a_r, a_n = channel_kernel(args[0], args[2], args[4], args[5])
    kappa = max(1.0, controlled_factor_kernel(a_r, a_n, r.mass, r.stiffness, *GAINS))
    assert force == kappa and limit == kappa


def _drifting_inputs(arm, joint, tip_acceleration):
    """The kernel's inputs with u_c along the contact point's own acceleration (b > 0)."""
    model, data = arm.model, arm.model.createData()
    from lwa4_posture_control.core.safety.contact_motion import point_jacobian_and_rate
    local = np.array([0.02, -0.03, 0.05])
    qdd = controlled_acceleration(model, data, Q, QD, arm.tip_frame_id, GAINS[2], tip_acceleration)
    pin.computeJointJacobiansTimeVariation(model, data, Q, QD)
    _, J_c, J_c_rate = point_jacobian_and_rate(model, data, joint, local)
    acceleration = J_c @ qdd + J_c_rate @ QD
    return _inputs(arm, Q, QD, joint, local, acceleration / np.linalg.norm(acceleration),
                   tip_acceleration)


@pytest.mark.parametrize("joint, region, tip_acceleration, v_max, sign", [
    (2, "abdomen", (0.0, 0.0, 0.0), 0.2, 1.0), (2, "abdomen", (0.0, 0.0, 0.0), 0.5, 1.0),
    (3, "chest", (0.0, 0.0, 0.0), 0.2, 1.0), (4, "abdomen", (1.0, 0.0, 0.0), 0.5, 1.0),
    (5, "thighs_knees", (0.0, 0.0, 0.0), 0.5, 1.0), (6, "hands_fingers", (0.0, 0.0, 2.0), 0.05, 1.0),
    (6, "hands_fingers", (0.0, 0.0, 2.0), 0.2, 1.0), (3, "chest", (0.0, 0.0, 0.0), 0.2, -1.0),
    (6, "hands_fingers", (0.0, 0.0, 2.0), 0.2, -1.0)])
def test_limit_is_the_lowest_speed_whose_peak_passes_the_limit(arm, body, joint, region,
                                                               tip_acceleration, v_max, sign):
    """The published v_max/limit is min(v_max/κ, v*), v* the lowest speed whose peak with the
    drift passes F_T, found by a scan and bisection of the forced closed form
    (``drift_controlled_peak_force``) at the kernel's midpoint masses: u_c along the contact
    point's own acceleration (b > 0: v* below v_max/κ, where two fixed-point steps stayed up
    to 5.6× above it) and against it (b < 0: v_max/κ)."""
    r = body.region(region)
    args = list(_drifting_inputs(arm, joint, tip_acceleration))
    args[4] = sign * args[4]
    ok, a_r_rate, a_n_rate, b = motion_inputs(*args, GAINS[2])
    assert sign * b > 0.1
    a_r, a_n = channel_kernel(args[0], args[2], args[4], args[5])
    kappa, peak_time = peak_kernel(a_r, a_n, r.mass, r.stiffness, *GAINS, 0.0)
    omega = math.sqrt(r.stiffness * (1.0 / r.mass + a_r + a_n))
    t_e = 0.5 * peak_time / omega                       # the kernel's midpoint masses
    a_r_e, a_n_e = a_r + a_r_rate * t_e, a_n + a_n_rate * t_e
    limit = v_max * math.sqrt(r.stiffness / (1.0 / r.mass + a_r + a_n))       # F_T of v_max

    def force(v):
        return drift_controlled_peak_force(a_r_e, a_n_e, r.mass, r.stiffness, *GAINS, v, b)
    frozen = v_max / max(1.0, kappa)
    speeds = np.linspace(1e-6, frozen, 121)
    above = [v for v in speeds if force(v) > limit]
    if above:
        lo, hi = above[0] - (speeds[1] - speeds[0]), above[0]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if force(mid) > limit else (mid, hi)
        exact = hi
    else:
        exact = frozen
    published = v_max / motion_factors(*args, r.mass, r.stiffness, *GAINS, 1e-3, v_max, True)[1]
    assert published == pytest.approx(exact, rel=1e-9)
    assert published <= exact * (1 + 1e-12)
    if sign < 0:
        assert published == frozen

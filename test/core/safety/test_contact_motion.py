"""The motion during a contact (core/safety/contact_motion.py) against independent computations:
finite differences of the contact point's position and of m_R along the motion, ODE
integrations of the 1-D and the controlled contact with the drift, and a full nonlinear
rigid-body contact of the arm (Pinocchio's ABA with the contact spring, adaptive RK)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.safety.body_model import load_body_model, predicted_force
from lwa4_posture_control.core.safety.contact_motion import (
    channel_terms, controlled_acceleration, drift_controlled_peak_force, drift_peak_force,
    free_arm_acceleration, motion_terms, moving_controlled_peak_force, point_jacobian_and_rate)
from lwa4_posture_control.core.safety.controlled_contact import (HORIZON_PERIODS,
                                                                 controlled_peak_force)
from lwa4_posture_control.errors import InvalidInput

GAINS = (400.0, 40.0, 50.0)
Q = np.radians([20.0, -40.0, 15.0, -60.0, 30.0, -35.0, 10.0])
#: joint speeds at about the URDF limits, distal joints fastest (the validation's misses)
QD = np.array([0.10, -0.20, 0.30, 0.40, -0.40, 1.20, -1.20])
LOCAL = np.array([0.02, -0.03, 0.05])


@pytest.fixture(scope="module")
def arm():
    return ArmModel()


def _point(arm, q, joint_id):
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, q)
    return data.oMi[joint_id].act(LOCAL)


def _inverse_mass(arm, q, joint_id, u):
    data = arm.model.createData()
    pin.computeJointJacobians(arm.model, data, q)
    pin.computeJointJacobiansTimeVariation(arm.model, data, q, np.zeros(arm.n))
    _, J, _ = point_jacobian_and_rate(arm.model, data, joint_id, LOCAL)
    M = pin.crba(arm.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    w = J.T @ u
    return float(w @ np.linalg.solve(M, w))


@pytest.mark.parametrize("joint", [2, 3, 5])
def test_drift_and_mass_rate_match_finite_differences(arm, joint):
    model, data = arm.model, arm.model.createData()
    qdd = free_arm_acceleration(model, data, Q, QD)
    u = np.array([0.3, -0.5, 0.8])
    u /= np.linalg.norm(u)
    v, b, a, a_rate = motion_terms(model, data, Q, QD, qdd, joint, LOCAL, u)
    h = 1e-4
    path = lambda t: Q + QD * t + 0.5 * qdd * t * t          # q(0), q̇(0), q̈(0) as given
    p = [u @ _point(arm, path(t), joint) for t in (-h, 0.0, h)]
    assert v == pytest.approx((p[2] - p[0]) / (2 * h), rel=1e-6, abs=1e-9)
    assert b == pytest.approx((p[2] - 2 * p[1] + p[0]) / h ** 2, rel=1e-4, abs=1e-6)
    assert a == pytest.approx(_inverse_mass(arm, Q, joint, u), rel=1e-10)
    fd = (_inverse_mass(arm, path(h), joint, u) - _inverse_mass(arm, path(-h), joint, u)) / (2 * h)
    assert a_rate == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_free_arm_acceleration_is_zero_torque_without_gravity(arm):
    model, data = arm.model, arm.model.createData()
    qdd = free_arm_acceleration(model, data, Q, QD)
    M = pin.crba(model, data, Q)
    M = np.triu(M) + np.triu(M, 1).T
    coriolis = pin.computeCoriolisMatrix(model, data, Q, QD) @ QD
    np.testing.assert_allclose(M @ qdd, -coriolis, atol=1e-9)


def test_controlled_acceleration_holds_the_tip_path(arm):
    """At zero tracking error the tip's acceleration is ẍ_d (J q̈ + J̇ q̇ = ẍ_d)."""
    model, data = arm.model, arm.model.createData()
    x_dd = np.array([0.1, -0.2, 0.05])
    qdd = controlled_acceleration(model, data, Q, QD, arm.tip_frame_id, 50.0, x_dd)
    tip = lambda t: arm.tip_position(Q + QD * t + 0.5 * qdd * t * t)
    h = 1e-4
    acc = arm._R_base @ ((tip(h) - 2 * tip(0.0) + tip(-h)) / h ** 2)
    np.testing.assert_allclose(acc, x_dd, atol=1e-4)


def _one_dimensional_ode(m_R, m_H, k, v, b, a_rate):
    """p̈ = b − (1/m_R + ȧt + 1/m_H)·k·p, p(0) = 0, ṗ(0) = v, to the first separation."""
    def rhs(t, x):
        return [x[1], b - (1.0 / m_R + a_rate * t + 1.0 / m_H) * k * x[0]]
    opened = lambda t, x: x[0] if t > 1e-9 else 1.0
    opened.terminal, opened.direction = True, -1
    horizon = 2.0 * 2.0 * math.pi / math.sqrt(k * (1.0 / m_R + 1.0 / m_H))
    sol = solve_ivp(rhs, (0.0, horizon), [0.0, v], rtol=1e-11, atol=1e-14, method="DOP853",
                    events=opened, dense_output=True)
    return k * sol.sol(np.linspace(0.0, sol.t[-1], 40001))[0].max()


@pytest.mark.parametrize("region, m_R, v, beta, gamma", [
    ("abdomen", 25.0, 0.013, 0.05, 0.0), ("chest", 12.0, 0.05, -0.04, 0.0),
    ("face", 2.0, 0.2, 0.2, 0.0), ("abdomen", 25.0, 0.03, 0.0, 0.03),
    ("pelvis", 15.0, 0.03, 0.03, -0.03)])
def test_one_dimensional_drift_matches_an_ode(region, m_R, v, beta, gamma):
    """Constant drift: exact; with the mass rate: to second order in γ (|γ| ≤ 0.03: 0.1 %)."""
    body = load_body_model().region(region)
    mu = 1.0 / (1.0 / m_R + 1.0 / body.mass)
    omega = math.sqrt(body.stiffness / mu)
    b, a_rate = beta * omega * v, gamma * omega / mu
    expected = _one_dimensional_ode(m_R, body.mass, body.stiffness, v, b, a_rate)
    got = drift_peak_force(m_R, body.mass, body.stiffness, v, b, a_rate)
    assert got == pytest.approx(expected, rel=1e-7 if gamma == 0 else 1e-3)
    assert drift_peak_force(m_R, body.mass, body.stiffness, v, 0.0) == pytest.approx(
        predicted_force(body, m_R, v), rel=1e-12)


def _controlled_ode(a_r, a_n, m_H, k, kp, kv, kn, v, b):
    """The controlled contact with the drift (``_moving_ode`` with constant masses)."""
    return _moving_ode(a_r, a_n, 0.0, 0.0, m_H, k, kp, kv, kn, v, b)


@pytest.mark.parametrize("a_r, a_n, region, v, b", [
    (1 / 3.0, 0.0, "chest", 0.1, 0.05), (0.01, 0.07, "abdomen", 0.03, 0.02),
    (0.01, 0.07, "abdomen", 0.03, -0.02), (0.8, -0.1, "face", 0.2, 0.3),
    (0.005, 0.03, "pelvis", 0.015, 0.01)])
def test_controlled_drift_matches_an_ode(a_r, a_n, region, v, b):
    body = load_body_model().region(region)
    expected = _controlled_ode(a_r, a_n, body.mass, body.stiffness, *GAINS, v, b)
    got = drift_controlled_peak_force(a_r, a_n, body.mass, body.stiffness, *GAINS, v, b)
    assert got == pytest.approx(expected, rel=1e-6)
    without = drift_controlled_peak_force(a_r, a_n, body.mass, body.stiffness, *GAINS, v, 0.0)
    assert without == pytest.approx(controlled_peak_force(a_r, a_n, body.mass, body.stiffness,
                                                          *GAINS, v), rel=1e-9)
    assert (got > without) == (b > 0)


def _full_contact_peak(arm, q, qd, joint_id, u, m_H, k):
    """The arm's rigid-body dynamics (Pinocchio ABA, zero torque, gravity off) hitting a mass
    m_H on a slide along u through a spring k: the peak force [N]."""
    model = pin.Model(arm.model)
    model.gravity.linear[:] = 0.0
    data, n = model.createData(), arm.n
    p0 = _point(arm, q, joint_id)

    def depth(x):
        pin.computeJointJacobians(model, data, x[:n])
        return data, u @ (data.oMi[joint_id].act(LOCAL) - p0) - x[2 * n]

    def rhs(t, x):
        data, d = depth(x)
        force = k * max(d, 0.0)
        J6 = pin.getJointJacobian(model, data, joint_id, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMi[joint_id].act(LOCAL) - data.oMi[joint_id].translation
        J = J6[:3] - np.cross(r, J6[3:].T).T
        qdd = pin.aba(model, data, x[:n], x[n:2 * n], -J.T @ u * force)
        return np.concatenate((x[n:2 * n], qdd, [x[-1], force / m_H]))

    opened = lambda t, x: depth(x)[1] if t > 1e-6 else 1.0
    opened.terminal, opened.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate((q, qd, [0.0, 0.0])), method="DOP853",
                    rtol=1e-10, atol=1e-13, events=opened, dense_output=True)
    return max(k * depth(sol.sol(t))[1] for t in np.linspace(0.0, sol.t[-1], 2001))


def test_motion_terms_predict_a_long_contact_of_the_arm(arm):
    """A slow point of link 3 (v_c 2 cm/s) while the wrist joints run fast, against the soft
    abdomen (≈ 100 ms): the frozen-posture ISO formula misses by more than 1 %, the motion
    terms bring it within 0.5 % of the full nonlinear contact."""
    body = load_body_model().region("abdomen")
    model, data = arm.model, arm.model.createData()
    joint = 3
    pin.computeJointJacobians(model, data, Q)
    pin.computeJointJacobiansTimeVariation(model, data, Q, QD)
    _, J, _ = point_jacobian_and_rate(model, data, joint, LOCAL)
    u = J @ QD / np.linalg.norm(J @ QD)
    qd = QD * (0.02 / np.linalg.norm(J @ QD))
    qd[5:] = QD[5:]                       # the wrist keeps its speed: it hardly moves link 3
    qdd = free_arm_acceleration(model, data, Q, qd)
    v, b, a, a_rate = motion_terms(model, data, Q, qd, qdd, joint, LOCAL, u)
    simulated = _full_contact_peak(arm, Q, qd, joint, u, body.mass, body.stiffness)
    iso = predicted_force(body, 1.0 / a, v)
    motion = drift_peak_force(1.0 / a, body.mass, body.stiffness, v, b, a_rate)
    assert abs(simulated / iso - 1.0) > 0.01
    assert abs(simulated / motion - 1.0) < 0.005


def test_bad_input_is_one_clear_error():
    with pytest.raises(InvalidInput, match="m_R"):
        drift_peak_force(0.0, 1.0, 1e4, 0.1, 0.0)
    with pytest.raises(InvalidInput, match="finite"):
        drift_peak_force(1.0, 1.0, 1e4, 0.1, math.nan)
    with pytest.raises(InvalidInput, match="drift"):
        drift_controlled_peak_force(0.1, 0.0, 1.0, 1e4, *GAINS, 0.1, math.inf)
    assert drift_peak_force(1.0, 1.0, 1e4, 0.0, 0.3) == 0.0


def test_channel_terms_match_the_channels_and_their_finite_differences(arm):
    from lwa4_posture_control.core.safety.controlled_contact import channel_inverse_masses
    model, data = arm.model, arm.model.createData()
    joint, u = 4, np.array([0.6, 0.0, -0.8])
    qdd = controlled_acceleration(model, data, Q, QD, arm.tip_frame_id, 50.0)
    a_r, a_n, a_r_rate, a_n_rate = channel_terms(model, data, Q, QD, arm.tip_frame_id, joint,
                                                 LOCAL, u)

    def channels(q):
        d = model.createData()
        pin.computeJointJacobians(model, d, q)
        pin.computeJointJacobiansTimeVariation(model, d, q, np.zeros(arm.n))
        pin.updateFramePlacements(model, d)
        J = pin.getFrameJacobian(model, d, arm.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        _, Jc, _ = point_jacobian_and_rate(model, d, joint, LOCAL)
        M = pin.crba(model, d, q)
        M_inv = np.linalg.inv(np.triu(M) + np.triu(M, 1).T)
        return np.array(channel_inverse_masses(J, Jc, u, M_inv))

    np.testing.assert_allclose((a_r, a_n), channels(Q), rtol=1e-9)
    h = 1e-5
    path = lambda t: Q + QD * t + 0.5 * qdd * t * t
    np.testing.assert_allclose((a_r_rate, a_n_rate), (channels(path(h)) - channels(path(-h))) / (2 * h),
                               rtol=1e-5, atol=1e-8)


def _moving_ode(a_r, a_n, a_r_rate, a_n_rate, m_H, k, kp, kv, kn, v, b):
    def rhs(t, x):
        y_r, yd_r, y_n, yd_n, z, zd = x
        force = k * (v * t + 0.5 * b * t * t + y_r + y_n - z)
        return [yd_r, -kp * y_r - kv * yd_r - (a_r + a_r_rate * t) * force, yd_n,
                -kn * yd_n - (a_n + a_n_rate * t) * force, zd, force / m_H]
    horizon = HORIZON_PERIODS * 2 * math.pi / math.sqrt(k * (1.0 / m_H + a_r + a_n))
    t = np.linspace(0.0, horizon, 30001)
    sol = solve_ivp(rhs, (0.0, horizon), np.zeros(6), t_eval=t, rtol=1e-11, atol=1e-14,
                    method="DOP853")
    y_r, _, y_n, _, z, _ = sol.y
    p = v * t + 0.5 * b * t * t + y_r + y_n - z
    opened = np.flatnonzero(p[1:] <= 0.0)
    end = opened[0] + 1 if opened.size else len(t)
    return k * p[:end].max()


@pytest.mark.parametrize("a_r, a_n, rates, region, v, b", [
    (0.05, 0.02, (0.03, 0.005), "abdomen", 0.06, 0.01),
    (0.009, 0.065, (-0.001, 0.09), "abdomen", 0.044, -0.005),
    (0.4, 0.2, (-0.2, 0.1), "chest", 0.2, 0.05), (0.6, 0.0, (0.0, 0.0), "face", 0.3, 0.2)])
def test_moving_controlled_contact_matches_an_ode(a_r, a_n, rates, region, v, b):
    body = load_body_model().region(region)
    expected = _moving_ode(a_r, a_n, *rates, body.mass, body.stiffness, *GAINS, v, b)
    got = moving_controlled_peak_force(a_r, a_n, *rates, body.mass, body.stiffness, *GAINS, v, b)
    assert got == pytest.approx(expected, rel=1e-6)
    if rates == (0.0, 0.0):
        assert got == pytest.approx(drift_controlled_peak_force(a_r, a_n, body.mass, body.stiffness,
                                                                *GAINS, v, b), rel=1e-6)

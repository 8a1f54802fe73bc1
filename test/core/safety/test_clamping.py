"""F_clamp (core/safety/clamping.py) against the linear programme it solves, solved
independently by scipy.optimize.linprog: max F ≥ 0 s.t. |g(q) + J_cᵀu_c F| ≤ τ_max per joint,
on random postures, contact points and directions, and in the edge cases (gravity alone
beyond a limit: infeasible, F_clamp = 0; no joint carrying the force: unbounded, ∞)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.safety.clamping import MIN_LEVER, clamping_force, clamping_force_at
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.interface import CONTACT_NAMES

LP_INFEASIBLE, LP_UNBOUNDED = 2, 3


def _lp(w, gravity, effort):
    """(status, F) of max F s.t. −τ_max ≤ g + wF ≤ τ_max, F ≥ 0 (linprog minimises −F)."""
    A = np.concatenate([w, -w])[:, None]
    b = np.concatenate([effort - gravity, effort + gravity])
    res = linprog(c=[-1.0], A_ub=A, b_ub=b, bounds=[(0.0, None)], method="highs")
    return res.status, (-res.fun if res.status == 0 else None)


def _point_jacobian(model, q, joint_id, local_point):
    """J of a point fixed in joint ``joint_id``'s frame, base frame = world here (Pinocchio)."""
    m, d = model.model, model.model.createData()
    pin.computeJointJacobians(m, d, q)
    p = d.oMi[joint_id].act(local_point)
    J6 = pin.getJointJacobian(m, d, joint_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    r = p - d.oMi[joint_id].translation
    J = J6[:3] + np.cross(J6[3:].T, r).T
    return model._R_base.T @ J


def test_clamping_force_equals_the_linear_programme_on_random_postures(model):
    rng = np.random.default_rng(19)
    lo, hi = model.limits.lower, model.limits.upper
    effort = model.limits.effort
    checked = 0
    for _ in range(200):
        q = rng.uniform(lo, hi)
        joint_id = int(rng.integers(1, model.n + 1))
        J = _point_jacobian(model, q, joint_id, rng.uniform(-0.1, 0.1, 3))
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        gravity = pin.computeGeneralizedGravity(model.model, model.model.createData(), q)
        status, expected = _lp(J.T @ u, gravity, effort)
        got = clamping_force_at(model, q, J, u)
        if status == LP_INFEASIBLE:
            assert got == 0.0
        else:
            assert status == 0, status
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)
            # the optimum sits on a joint's effort limit: one torque saturated, none beyond
            tau = gravity + (J.T @ u) * got
            assert np.all(np.abs(tau) <= effort * (1 + 1e-12))
            assert np.max(np.abs(tau) / effort) == pytest.approx(1.0, rel=1e-9)
        checked += status == 0
    assert checked >= 150     # most random postures are feasible for this arm


def _weak_joint(model, q0):
    """(g(q0), effort limits with the most loaded joint's at half its gravity torque, that joint)."""
    gravity = model.gravity_torque(q0)
    joint = int(np.argmax(np.abs(gravity)))
    assert abs(gravity[joint]) > 1.0                      # a joint that carries weight at q0
    effort = model.limits.effort.copy()
    effort[joint] = 0.5 * abs(gravity[joint])            # a drive too weak to hold the arm
    return gravity, effort, joint


def test_gravity_beyond_a_limit_that_no_push_relieves_is_infeasible_and_gives_zero(model, q0):
    gravity, effort, joint = _weak_joint(model, q0)
    rng = np.random.default_rng(7)
    for case in range(30):
        w = rng.normal(scale=0.3, size=model.n)
        # pressing on the person adds to the weak joint's load (or does not touch it)
        w[joint] = 0.0 if case == 0 else abs(w[joint]) * np.sign(gravity[joint])
        assert _lp(w, gravity, effort)[0] == LP_INFEASIBLE
        assert clamping_force(w, gravity, effort) == 0.0


def test_gravity_beyond_a_limit_that_a_push_relieves_gives_the_lp_maximum(model, q0):
    """The arm leaning on the person: the LP is feasible from F_lo > 0 on; F_clamp is its
    maximum, not 0 (0 would understate what a clamped body part receives)."""
    gravity, effort, joint = _weak_joint(model, q0)
    rng = np.random.default_rng(8)
    feasible = 0
    for _ in range(40):
        w = rng.normal(scale=0.3, size=model.n)
        w[joint] = -abs(w[joint]) * np.sign(gravity[joint])
        status, expected = _lp(w, gravity, effort)
        got = clamping_force(w, gravity, effort)
        if status == LP_INFEASIBLE:
            assert got == 0.0
            continue
        assert status == 0
        assert got == pytest.approx(expected, rel=1e-9)
        tau = gravity + w * got
        assert np.all(np.abs(tau) <= effort * (1 + 1e-12))
        assert abs(gravity[joint] + w[joint] * 0.0) > effort[joint]   # not feasible at F = 0
        feasible += 1
    assert feasible >= 10


def test_no_joint_carrying_the_force_is_unbounded_and_gives_infinity(model, q0):
    gravity = model.gravity_torque(q0)
    w = np.full(model.n, 0.5 * MIN_LEVER)
    assert _lp(np.zeros(model.n), gravity, model.limits.effort)[0] == LP_UNBOUNDED
    assert clamping_force(w, gravity, model.limits.effort) == math.inf


def test_the_contact_monitor_reports_f_clamp_and_f_s_of_the_closest_pair(model, q0):
    body = load_body_model()
    monitor = ContactMonitor(model, body)
    rng = np.random.default_rng(3)
    for region in ("face", "hands_fingers", "chest"):
        for _ in range(5):
            q = q0 + rng.uniform(-0.3, 0.3, model.n)
            state = model.state(q, rng.uniform(-0.2, 0.2, model.n))
            person = BodyPoints.single(rng.uniform([-0.6, -0.5, 0.3], [0.6, 0.5, 1.0]), 0.05, region)
            contact = monitor.evaluate(state, person)
            status, expected = _lp(contact.jacobian.T @ contact.direction,
                                   model.gravity_torque(q), model.limits.effort)
            assert status == 0
            assert contact.clamping_force == pytest.approx(expected, rel=1e-9)
            assert contact.clamping_force_limit == body.region(region).max_force
            values = dict(zip(CONTACT_NAMES, contact.values))
            assert values["clamping_force"] == contact.clamping_force
            assert values["clamping_force_limit"] == body.region(region).max_force


def test_bad_input_is_one_clear_error(model, q0):
    J = np.zeros((3, model.n))
    with pytest.raises(InvalidInput, match="Jacobian"):
        clamping_force_at(model, q0, np.zeros((2, model.n)), [1.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match="non-zero"):
        clamping_force_at(model, q0, J, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidInput, match="finite"):
        clamping_force_at(model, q0, J, [math.nan, 0.0, 1.0])

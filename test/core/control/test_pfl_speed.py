"""The objective maximize_pfl_speed (core/control/pfl_speed.py): its measure against an
independent computation of a_i/V_i (numpy's pinv, M from Pinocchio's CRBA, the body model's
v_max), its gradient against central finite differences with the points held in their links,
the self-motion's approach within its budget, and the ramp's ġ against the rate of the g it
applies."""

import math

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.control.objectives import make_objective
from lwa4_posture_control.core.control.pfl_speed import (BUDGET_SHARE, CLEARANCE_BAND, UPDATE_PERIOD,
                                                         NearPair, PflSpeedMeasure, PflSpeedSubtask,
                                                         budget_scale, near_pair)
from lwa4_posture_control.core.safety.body_model import load_body_model, permissible_speed
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.safety.path_scaling import near_pairs

SAFETY_FACTOR = 0.8
H = 1e-6


@pytest.fixture(scope="module")
def monitor(model):
    return ContactMonitor(model, load_body_model())


def _person(model, q, rng):
    """A face and a skull 0.12–0.3 m from random points of the arm at q."""
    joints = model.joint_placements(q)
    points = []
    for index in rng.choice(np.arange(3, 8), size=2, replace=False):
        direction = rng.normal(size=3)
        points.append(joints[index] + direction / np.linalg.norm(direction) * rng.uniform(0.2, 0.35))
    return BodyPoints(points, [0.08, 0.1], ("face", "skull_forehead"))


def _scenes(model, monitor, count=4, seed=5):
    """(q, person, x′, pairs) with every pair of the arm within 1 m."""
    rng = np.random.default_rng(seed)
    while count:
        q = rng.uniform(0.6 * model.limits.lower, 0.6 * model.limits.upper)
        state = model.state(q, np.zeros(model.n))
        if np.linalg.svd(state.J, compute_uv=False)[-1] < 0.05:
            continue                          # keep away from singular tips (undamped J⁺)
        person = _person(model, q, rng)
        contacts = [c for c in near_pairs(monitor, state, person, 1.0) if c.distance > 0.02]
        if len(contacts) < 4:
            continue
        count -= 1
        yield q, person, rng.normal(scale=0.2, size=3), contacts


def _moved_pairs(monitor, contacts, person, q):
    """The pairs' points, held in their links, at another posture q."""
    body_model = monitor.body_model
    pairs = []
    for c in contacts:
        p, J_p = monitor.point_jacobian(q, c.joint_id, c.local_point)
        region = body_model.region(c.region)
        pairs.append(NearPair(p, J_p, c.body_centre.copy(), float(person.radii[c.body_index]),
                              region.force_limit, region.mass, region.stiffness))
    return pairs


def test_measure_against_an_independent_computation(model, monitor):
    body_model = load_body_model()
    for q, person, x_prime, contacts in _scenes(model, monitor):
        state = model.state(q, np.zeros(model.n))
        measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, 2.0)   # every pair fully in
        pairs = [near_pair(c, person, monitor) for c in contacts]
        evaluation = measure.evaluate(state, pairs, x_prime, gradient=False)
        M = pin.crba(model.model, model.model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        v = np.linalg.pinv(state.J) @ x_prime
        for c, ratio in zip(contacts, evaluation.ratios):
            u = (c.body_centre - c.contact_point) / np.linalg.norm(c.body_centre - c.contact_point)
            w = c.jacobian.T @ u
            with np.errstate(divide="ignore"):        # w = 0 (link 1 along its axis): m_R = ∞
                m_R = 1.0 / (w @ np.linalg.solve(M, w))
            v_max = permissible_speed(body_model.region(c.region), m_R)
            assert ratio == pytest.approx((w @ v) / (SAFETY_FACTOR * v_max), rel=1e-7, abs=1e-10)
        top = max(1.0, evaluation.ratios.max())
        assert top <= evaluation.value <= top + math.log(len(pairs) + 1) / measure.smoothness


def test_gradient_matches_central_differences(model, monitor):
    in_band = 0
    for q, person, x_prime, contacts in _scenes(model, monitor):
        # D puts the second-closest pair inside the clearance band: c(d) and c′(d) both act
        distances = sorted(c.distance for c in contacts)
        pfl_distance = distances[1] + 0.5 * CLEARANCE_BAND
        measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, pfl_distance, smoothness=3.0)

        def f(q_eval):
            state = model.state(q_eval, np.zeros(model.n))
            return measure.evaluate(state, _moved_pairs(monitor, contacts, person, q_eval),
                                    x_prime, gradient=False).value

        state = model.state(q, np.zeros(model.n))
        evaluation = measure.evaluate(state, _moved_pairs(monitor, contacts, person, q), x_prime,
                                      cutoff=0.0)
        numeric = np.array([(f(q + H * e) - f(q - H * e)) / (2 * H) for e in np.eye(model.n)])
        assert np.linalg.norm(numeric) > 1e-3, "the scene must have a gradient to check"
        np.testing.assert_allclose(evaluation.gradient, numeric, rtol=1e-5,
                                   atol=1e-6 * np.linalg.norm(numeric))
        in_band += sum(0.0 < pfl_distance - c.distance < CLEARANCE_BAND for c in contacts)
    assert in_band >= 4


def test_self_motion_approach_within_its_budget(model, monitor):
    for q, person, x_prime, contacts in _scenes(model, monitor, seed=11):
        state = model.state(q, np.zeros(model.n))
        measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, 2.0)
        evaluation = measure.evaluate(state, [near_pair(c, person, monitor) for c in contacts], x_prime)
        g = -50.0 * evaluation.gradient             # a large gain: the budget must bind
        scale = budget_scale(evaluation, g)
        assert 0.0 <= scale <= 1.0
        N = np.eye(model.n) - np.linalg.pinv(state.J) @ state.J
        b = np.array([w @ N @ (scale * g) for w in evaluation.directions])
        assert np.all(b <= BUDGET_SHARE * evaluation.budgets * (1 + 1e-9))


def test_ramp_rate_is_the_rate_of_the_applied_g(model, monitor, q0):
    state = model.state(q0, np.zeros(model.n))
    tip = state.x
    person = BodyPoints([tip + (0.0, -0.25, 0.0), tip + (0.0, 0.25, 0.05)], [0.08, 0.08], ("face", "face"))
    monitor.evaluate(state, person)
    subtask = PflSpeedSubtask(monitor, SAFETY_FACTOR, 0.3)
    x_prime = np.array([0.0, -0.2, 0.0])
    dt = 1e-3
    times = np.arange(0, 5 * UPDATE_PERIOD, dt)
    gs, rates = [], []
    for t in times:
        _, g, rate = subtask.subtask(state, person, t, x_prime, 2.0)
        gs.append(g)
        rates.append(rate)
    gs, rates = np.array(gs), np.array(rates)
    assert np.linalg.norm(gs[-1]) > 1e-3, "the person near the moving tip must give a g"
    np.testing.assert_allclose(gs[0], 0.0)              # ramps in from rest
    # ġ of each cycle is the slope the applied g follows to the next cycle
    np.testing.assert_allclose(np.diff(gs, axis=0), rates[:-1] * dt, atol=1e-12)
    _, g, rate = subtask.subtask(state, None, len(times) * dt, x_prime, 2.0)   # the person is gone
    np.testing.assert_allclose(g, gs[-1] + rates[-1] * dt, atol=1e-12)        # g continuous
    np.testing.assert_allclose(rate, -g / UPDATE_PERIOD, atol=1e-12)          # ramps to rest


def test_registered_and_quiet_at_the_tip(model, q0):
    objective = make_objective("maximize_pfl_speed")
    assert objective.acts_at_contacts and not objective.ascend
    state = model.state(q0, np.zeros(model.n))
    assert objective.value(state, np.array([1.0, 0, 0])) == 1.0
    np.testing.assert_array_equal(objective.gradient(state, np.array([1.0, 0, 0])), 0.0)

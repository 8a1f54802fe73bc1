"""The objective maximize_pfl_speed (core/control/pfl_speed.py): its measure against an
independent computation of a_i/V_i (numpy's pinv, M from Pinocchio's CRBA, the body model's
v_max), its gradient against central finite differences with the points held in their links,
the self-motion's approach within its budget, and the ramp's ġ against the rate of the g it
applies. The compiled measure (and the subtask's own gathering of the pairs) against a plain
numpy composition of the formulas with Pinocchio's ABA derivatives (``_reference``: the
objective as it was before it was compiled)."""

import math

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.control.objectives import make_objective
from lwa4_posture_control.core.control.budget_projection import PROJECTION_SWEEPS, project_into_budget
from lwa4_posture_control.core.control.pfl_speed import (BUDGET_HORIZON_TIME, BUDGET_QUERY, BUDGET_SHARE, CLEARANCE_BAND,
                                                         GAIN_SCALE, LOOK_AHEAD_TIME, SMOOTHNESS,
                                                         RAMP_TIME, UPDATE_PERIOD, WEIGHT_CUTOFF, NearPair,
                                                         NearPairs, PflSpeedMeasure, PflSpeedSubtask,
                                                         T_INERTIA, T_W, near_pair)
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


def _contraction(J, axes, u):
    """uᵀH (n×n) of the point whose Jacobian is J: [i, k] = (u × z_i)·J[:, k] for i ≤ k, symmetric."""
    S = np.cross(u, axes.T) @ J
    return np.triu(S) + np.triu(S, 1).T


def _smoothstep(s):
    return (0.0, 0.0) if s <= 0 else (1.0, 0.0) if s >= 1 else (s * s * (3 - 2 * s), 6 * s * (1 - s))


def _reference(model, state, pairs, x_prime, pfl_distance, smoothness=SMOOTHNESS, cutoff=WEIGHT_CUTOFF,
               look_ahead=0.0):
    """(f, ∇f, ρ, π, V, w) of pfl_speed's docstring in numpy, the inertia term from Pinocchio's
    ABA derivatives (∂(M⁻¹w)/∂q at q̇ = 0, gravity off), pair by pair; the clearance at the
    look-ahead distance d − T_a·a."""
    derivative_model = pin.Model(model.model)
    derivative_model.gravity.linear[:] = 0.0
    data = derivative_model.createData()
    J, axes, n = state.J, state.axes, model.n
    A = J @ J.T
    y = np.linalg.solve(A, x_prime)
    J_pinv = np.linalg.solve(A, J).T
    N, v = np.eye(n) - J_pinv @ J, J.T @ y
    rows = []
    for p in pairs:
        gap = np.linalg.norm(p.centre - p.point)
        u = (p.centre - p.point) / gap
        w = p.jacobian.T @ u
        lam = state.M_inv @ w
        mu = 1.0 / (1.0 / p.human_mass + w @ lam)
        K = math.sqrt(p.stiffness) / (SAFETY_FACTOR * p.force_limit)
        a = w @ v
        c, dc = _smoothstep((pfl_distance - (gap - p.radius - look_ahead * a)) / CLEARANCE_BAND)
        rows.append((p, gap, u, w, lam, mu, K, a, K * math.sqrt(mu) * a, c, dc))
    ratios = np.array([row[9] * row[8] for row in rows])
    top = max(1.0, ratios.max())
    # a pair beyond the clearance band (c = 0) is not in the sum
    exponentials = np.where([row[9] > 0.0 for row in rows], np.exp(smoothness * (ratios - top)), 0.0)
    total = math.exp(smoothness * (1.0 - top)) + exponentials.sum()
    weights = exponentials / total
    grad = np.zeros(n)
    for weight, (p, gap, u, w, lam, mu, K, a, ratio, c, dc) in zip(weights, rows):
        if weight <= cutoff:
            continue
        J_p = p.jacobian
        G = _contraction(J_p, axes, u) - J_p.T @ (J_p - np.outer(u, u @ J_p)) / gap
        grad_a = (G @ v - _contraction(J, axes, J_pinv.T @ w) @ v + _contraction(J, axes, y) @ (N @ w))
        ddq_dq = pin.computeABADerivatives(derivative_model, data, state.q, np.zeros(n), w)[0]
        grad_h = 2.0 * (G @ lam) + w @ ddq_dq
        grad_ratio = K * (math.sqrt(mu) * grad_a - 0.5 * a * mu ** 1.5 * grad_h)
        # d̂ = d − T_a·a: ∇d̂ = −w − T_a∇a
        grad += weight * (c * grad_ratio + ratio * (dc / CLEARANCE_BAND) * (w + look_ahead * grad_a))
    budgets = np.array([1.0 / (row[6] * math.sqrt(row[5])) for row in rows])
    return (top + math.log(total) / smoothness, grad, ratios, weights, budgets,
            np.array([row[3] for row in rows]))


@pytest.mark.parametrize("look_ahead", [0.0, 0.5])
@pytest.mark.parametrize("count", [3, None])   # fewer pairs than joints, and more (Λ's columns)
def test_compiled_measure_equals_the_numpy_reference(model, monitor, count, look_ahead):
    cut = {SMOOTHNESS: 0, 40.0: 0}      # pairs left out of ∇f
    for q, person, x_prime, contacts in _scenes(model, monitor, seed=7):
        contacts = sorted(contacts, key=lambda c: c.distance)[:count]
        if count is None:
            assert len(contacts) > model.n, "the scene must take the per-column path"
        distances = sorted(c.distance for c in contacts)
        pfl_distance = distances[1] + 0.5 * CLEARANCE_BAND      # c(d) and c′(d) both act
        state = model.state(q, np.zeros(model.n))
        pairs = [near_pair(c, person, monitor) for c in contacts]
        # x′ scaled (ρ is linear in it) so that the largest ρ is 1.5: the pairs bind, and
        # with β = 40 the weights of all but the top pairs fall below the cutoff
        ratios = PflSpeedMeasure(model.model, SAFETY_FACTOR, pfl_distance).evaluate(
            state, pairs, x_prime, gradient=False).ratios
        top = ratios.max() if ratios.max() > -ratios.min() else ratios.min()
        x_prime = x_prime * (1.5 / top)
        if look_ahead:          # D from the look-ahead distances d − T_a·a: c(d̂) and c′(d̂) both act
            plain = PflSpeedMeasure(model.model, SAFETY_FACTOR, pfl_distance).evaluate(
                state, pairs, x_prime, gradient=False)
            ahead = np.array([c.distance for c in contacts]) - look_ahead * (plain.directions @ plain.tip.v)
            pfl_distance = np.sort(ahead)[1] + 0.5 * CLEARANCE_BAND
        for smoothness in (SMOOTHNESS, 40.0):
            measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, pfl_distance, smoothness=smoothness,
                                      look_ahead=look_ahead)
            evaluation = measure.evaluate(state, pairs, x_prime)
            cut[smoothness] += int(np.sum(evaluation.weights <= WEIGHT_CUTOFF))
            value, grad, ratios, weights, budgets, directions = _reference(
                model, state, pairs, x_prime, pfl_distance, smoothness, look_ahead=look_ahead)
            assert evaluation.value == pytest.approx(value, rel=1e-12)
            np.testing.assert_allclose(evaluation.ratios, ratios, rtol=1e-10, atol=1e-14)
            np.testing.assert_allclose(evaluation.weights, weights, rtol=1e-10, atol=1e-14)
            np.testing.assert_allclose(evaluation.budgets, budgets, rtol=1e-12)
            np.testing.assert_allclose(evaluation.directions, directions, rtol=1e-12, atol=1e-15)
            assert np.linalg.norm(grad) > 1e-3, "the scene must have a gradient to compare"
            np.testing.assert_allclose(evaluation.gradient, grad, rtol=1e-8,
                                       atol=1e-10 * np.linalg.norm(grad))
    assert cut[40.0] > 0, "the cutoff must act in some scene"


@pytest.mark.parametrize("count", [3, 12])   # per pair, and per column of Λ (more pairs than joints)
def test_inertia_term_against_differences_of_the_mass_matrix(model, count):
    """Σ_i κ_i λ_iᵀ(∂M/∂q)λ_i against central differences of λᵀM(q)λ (CRBA)."""
    rng = np.random.default_rng(count)
    n = model.n
    measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, 0.3)
    q = rng.uniform(0.5 * model.limits.lower, 0.5 * model.limits.upper)
    terms = np.zeros((count, T_W + 2 * n))
    terms[:, T_INERTIA] = rng.normal(size=count)
    terms[0, T_INERTIA] = 0.0                   # a pair left out
    terms[:, T_W + n:] = rng.normal(size=(count, n))
    data = model.model.createData()

    def quadratic(q_eval):
        M = pin.crba(model.model, data, q_eval)
        M = np.triu(M) + np.triu(M, 1).T
        return sum(row[T_INERTIA] * row[T_W + n:] @ M @ row[T_W + n:] for row in terms)

    numeric = np.array([(quadratic(q + H * e) - quadratic(q - H * e)) / (2 * H) for e in np.eye(n)])
    np.testing.assert_allclose(measure.inertia_term(q, terms), numeric, rtol=1e-6,
                               atol=1e-7 * np.linalg.norm(numeric))


def test_subtask_gathers_the_monitors_pairs(model, monitor):
    """The sub-task's pairs (the monitor's distances of the cycle, one Jacobian pass) are the
    ``near_pair``s of ``near_pairs``' contacts; a state the monitor did not evaluate last is
    evaluated anew."""
    subtask = PflSpeedSubtask(monitor, SAFETY_FACTOR, 1.0)
    for q, person, x_prime, _ in _scenes(model, monitor, count=2, seed=3):
        state = model.state(q, np.zeros(model.n))
        other = model.state(q + 0.05, np.zeros(model.n))
        monitor.evaluate(other, person)                 # the monitor's last state is another
        near = monitor.near_points(state, person, 1.0)
        contacts = near_pairs(monitor, state, person, 1.0)
        assert [(link, body) for link, body, *_ in near] == [(c.link_index, c.body_index) for c in contacts]
        np.testing.assert_allclose([d for *_, d, _ in near], [c.distance for c in contacts], atol=1e-15)
        _, bodies, joints, _, world = zip(*near)
        bodies = np.array(bodies)
        pairs = subtask.measure.pairs_at(state.q, np.array(joints), np.array(world), model._base,
                                         person.points[bodies], subtask._body_params(person)[bodies])
        expected = NearPairs.of([near_pair(c, person, monitor) for c in contacts])
        for name in ("points", "jacobians", "centres", "params"):
            np.testing.assert_allclose(getattr(pairs, name), getattr(expected, name), rtol=1e-12,
                                       atol=1e-14, err_msg=name)
        # the sub-task's g* is the reference's over the pairs whose look-ahead distance
        # d − T_a·a is within D, projected into the budget of the pairs within reach; D
        # splits the scene's pairs, and the sub-task queries those within D + BUDGET_QUERY
        def approaches(pairs):
            return np.array([p.jacobian.T @ ((p.centre - p.point) / np.linalg.norm(p.centre - p.point))
                             for p in pairs]) @ (np.linalg.pinv(state.J) @ x_prime)
        everyone = [near_pair(c, person, monitor) for c in contacts]
        D = float(np.median([c.distance for c in contacts] - LOOK_AHEAD_TIME * approaches(everyone)))
        contacts = near_pairs(monitor, state, person, D + BUDGET_QUERY)
        everyone = [near_pair(c, person, monitor) for c in contacts]
        value, target = PflSpeedSubtask(monitor, SAFETY_FACTOR, D)._target(state, person, x_prime, 2.0)
        a, distances = approaches(everyone), np.array([c.distance for c in contacts])
        acting = distances - LOOK_AHEAD_TIME * a < D
        assert acting.any() and not acting.all(), "the scene must have pairs on both sides"
        f, grad, *_ = _reference(model, state, [p for p, keep in zip(everyone, acting) if keep],
                                 x_prime, D, look_ahead=LOOK_AHEAD_TIME)
        assert value == pytest.approx(f, rel=1e-12)
        g = -2.0 * GAIN_SCALE * grad
        evaluation = subtask.measure.evaluate(state, NearPairs.of(everyone), x_prime, gradient=False)
        reach = D + np.abs(evaluation.directions) @ model.limits.velocity * BUDGET_HORIZON_TIME
        budgeted = distances <= reach
        expected = np.empty(model.n)
        project_into_budget(evaluation.directions[budgeted], evaluation.budgets[budgeted],
                            a[budgeted], evaluation.tip.N, g, BUDGET_SHARE, PROJECTION_SWEEPS, expected)
        np.testing.assert_allclose(target, expected, rtol=1e-7, atol=1e-9 * np.linalg.norm(g))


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


@pytest.mark.parametrize("look_ahead", [0.0, 0.5])
def test_gradient_matches_central_differences(model, monitor, look_ahead):
    """∇f against central differences, with the clearance at the present distances and at the
    look-ahead ones d − T_a·a (then ∇d̂ = −w − T_a∇a: the path approach's gradient acts twice)."""
    in_band = 0
    for q, person, x_prime, contacts in _scenes(model, monitor):
        # D puts the second-closest pair inside the clearance band: c(d̂) and c′(d̂) both act
        state = model.state(q, np.zeros(model.n))
        plain = PflSpeedMeasure(model.model, SAFETY_FACTOR, 1.0).evaluate(
            state, _moved_pairs(monitor, contacts, person, q), x_prime, gradient=False)
        ahead = np.array([c.distance for c in contacts]) - look_ahead * (plain.directions @ plain.tip.v)
        pfl_distance = np.sort(ahead)[1] + 0.5 * CLEARANCE_BAND
        measure = PflSpeedMeasure(model.model, SAFETY_FACTOR, pfl_distance, smoothness=3.0,
                                  look_ahead=look_ahead)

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
        in_band += int(np.sum((0.0 < pfl_distance - ahead) & (pfl_distance - ahead < CLEARANCE_BAND)))
    assert in_band >= 4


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
    np.testing.assert_allclose(rate, -g / RAMP_TIME, atol=1e-12)              # ramps to rest


def test_registered_and_quiet_at_the_tip(model, q0):
    objective = make_objective("maximize_pfl_speed")
    assert objective.acts_at_contacts and not objective.ascend
    state = model.state(q0, np.zeros(model.n))
    assert objective.value(state, np.array([1.0, 0, 0])) == 1.0
    np.testing.assert_array_equal(objective.gradient(state, np.array([1.0, 0, 0])), 0.0)


def test_no_pairs_is_full_speed_and_no_gradient(model, q0):
    state = model.state(q0, np.zeros(model.n))
    evaluation = PflSpeedMeasure(model.model, SAFETY_FACTOR, 0.3).evaluate(state, [], np.array([0.0, 0.2, 0.0]))
    assert evaluation.value == 1.0 and evaluation.ratios.size == 0
    np.testing.assert_array_equal(evaluation.gradient, 0.0)

"""Objective values, gradients and gradient rates against finite differences."""

import numpy as np
import pytest

from lwa4_posture_control.core.robot.limits import LimitSettings
from lwa4_posture_control.core.control.objectives import OBJECTIVES, make_objective
from lwa4_posture_control.errors import UnknownObjective
from core_sampling import random_states, random_unit, relative_error

H = 1e-6
NAMES = sorted(OBJECTIVES)
_NO_LIMITS = LimitSettings(joint_limit_margin=0.0, joint_limit_gain=0.0, speed_limit_fraction=0.0)


def _value(model, objective, q, u):
    return objective.value(model.state(q, np.zeros(model.n)), u)


@pytest.mark.parametrize("name", NAMES)
def test_gradient_matches_central_differences(model, name):
    objective = make_objective(name)
    rng = np.random.default_rng(0)
    for q, qd in random_states(model, 5):
        u = random_unit(rng)
        grad = objective.gradient(model.state(q, qd), u)
        fd = np.array([(_value(model, objective, q + H * e, u) - _value(model, objective, q - H * e, u)) / (2 * H)
                       for e in np.eye(model.n)])
        if name == "none":
            assert np.all(grad == 0.0) and np.all(fd == 0.0)
        else:
            assert relative_error(grad, fd) <= 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_gradient_rate_matches_finite_difference_along_motion(model, name):
    """d(∇f)/dt with both q and u changing (a moving person) against a central difference."""
    objective = make_objective(name)
    rng = np.random.default_rng(1)
    for q, qd in random_states(model, 5, seed=1):
        u, u_rate = random_unit(rng), rng.normal(size=3)
        rate = objective.gradient_rate(model.state(q, qd), u, u_rate)
        gp = objective.gradient(model.state(q + H * qd, qd), u + H * u_rate)
        gm = objective.gradient(model.state(q - H * qd, qd), u - H * u_rate)
        fd = (gp - gm) / (2 * H)
        if name == "none":
            assert np.all(rate == 0.0)
        else:
            assert relative_error(rate, fd) <= 1e-5


def test_force_measure_is_inverse_square_of_transmission_ratio(model, q0):
    """f = uᵀJJᵀu = φ⁻² with φu on the force ellipsoid (φu)ᵀ(JJᵀ)(φu) = 1, eq. (6)–(8)."""
    J = model.state(q0, np.zeros(7)).J
    u = np.array([1.0, 0.0, 0.0])
    f = make_objective("minimize_force").value(model.state(q0, np.zeros(7)), u)
    phi = 1.0 / np.sqrt(f)
    assert np.isclose((phi * u) @ (J @ J.T) @ (phi * u), 1.0)


def test_effective_mass_value(model, q0):
    state = model.state(q0, np.zeros(7))
    u = np.array([1.0, 0.0, 0.0])
    Lambda = np.linalg.inv(state.J @ np.linalg.inv(state.M) @ state.J.T)   # task-space inertia
    expected = 1.0 / (u @ np.linalg.inv(Lambda) @ u)
    assert np.isclose(make_objective("minimize_effective_mass").value(state, u), expected)


def test_ascend_descend_signs(model, q0):
    state = model.state(q0, np.full(7, 0.1))
    u = np.array([1.0, 0.0, 0.0])
    _, g_min, _ = make_objective("minimize_force").subtask(state, u, np.zeros(3), 2.0)
    _, g_max, _ = make_objective("maximize_force").subtask(state, u, np.zeros(3), 2.0)
    grad = make_objective("minimize_force").gradient(state, u)
    assert np.allclose(g_min, 2.0 * grad) and np.allclose(g_max, -2.0 * grad)


def test_unknown_objective_lists_accepted_names():
    with pytest.raises(UnknownObjective) as err:
        make_objective("minimise_force")
    for name in NAMES:
        assert name in str(err.value)
    assert isinstance(err.value, ValueError)


def test_a_subclass_that_overrides_the_maths_runs_its_own_code(model, q0):
    """A compiled objective's subclass with its own gradient is evaluated through ``subtask``
    (numpy), not through the compiled form it inherited."""
    from lwa4_posture_control.core.control.controller import PostureController
    from lwa4_posture_control.core.control.objectives import EXTERNAL, FORCE_MEASURE, MinimizeForce

    class Doubled(MinimizeForce):
        name = "doubled"

        def evaluate(self, state, u, u_rate):
            value, grad, grad_rate = super().evaluate(state, u, u_rate)
            return value, 2.0 * grad, 2.0 * grad_rate

    assert MinimizeForce.kernel_objective == FORCE_MEASURE and Doubled.kernel_objective == EXTERNAL
    x = model.tip_position(q0)
    args = (q0, np.full(7, 0.1), x, np.zeros(3), np.zeros(3), [1.0, 0.0, 0.0])
    plain = PostureController(model, MinimizeForce(), limits=_NO_LIMITS).compute(*args)
    doubled = PostureController(model, Doubled(), limits=_NO_LIMITS).compute(*args)
    assert np.allclose(doubled.subtask_vector, 2.0 * plain.subtask_vector, rtol=1e-12, atol=1e-15)

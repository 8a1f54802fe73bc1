"""The eq. (2)–(4) controller against identities and Pinocchio's forward dynamics."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.control.controller import Gains, PostureController
from lwa4_posture_control.core.control.objectives import OBJECTIVES
from lwa4_posture_control.core.numerics.pseudo_inverse import damped_pseudo_inverse
from lwa4_posture_control.errors import InvalidInput, UnknownObjective
from core_sampling import random_states, random_unit, relative_error


def _desired(model, q, rng):
    """A desired tip motion near the current tip."""
    return model.tip_position(q) + rng.normal(scale=1e-3, size=3), rng.normal(scale=0.02, size=3), \
        rng.normal(scale=0.05, size=3)


@pytest.mark.parametrize("name", sorted(OBJECTIVES))
def test_null_space_acceleration_does_not_disturb_the_task(model, name):
    """J·θ̈_N = 0 at random non-singular states (docs/design.md)."""
    controller = PostureController(model, name, saturate=False)
    rng = np.random.default_rng(0)
    for q, qd in random_states(model, 8, min_sigma=0.1):
        out = controller.compute(q, qd, *_desired(model, q, rng), random_unit(rng), rng.normal(size=3))
        J = model.state(q, qd).J
        assert np.linalg.norm(J @ out.null_space_acceleration) <= 1e-9 * max(
            1.0, np.linalg.norm(out.null_space_acceleration))


@pytest.mark.parametrize("compensation", ["full", "paper"])
def test_full_model_gives_the_commanded_task_and_null_space_accelerations(model, compensation):
    """With τ of eq. (2) and N_c = Cq̇ + g, ABA's q̈ satisfies Jq̈ + J̇q̇ = ẍ_d + K_v ė + K_p e and
    Nq̈ = θ̈_N. With N_c = g only, the residual equals M⁻¹ times the missing Coriolis torque."""
    gains = Gains(kp=400.0, kv=40.0, kn=50.0, k=2.0)
    controller = PostureController(model, "minimize_force", gains, compensation, saturate=False)
    data = model.model.createData()
    rng = np.random.default_rng(1)
    for q, qd in random_states(model, 6, min_sigma=0.1):
        x_d, xd_d, xdd_d = _desired(model, q, rng)
        out = controller.compute(q, qd, x_d, xd_d, xdd_d, random_unit(rng))
        s = model.state(q, qd)
        qdd = pin.aba(model.model, data, q, qd, out.tau)
        if compensation == "paper":
            coriolis = s.nonlinear - s.gravity
            qdd = qdd + np.linalg.solve(s.M, coriolis)   # undo the uncompensated part
        task_acc = xdd_d + 40.0 * (xd_d - s.J @ qd) + 400.0 * (x_d - s.x)
        assert relative_error(s.J @ qdd + s.Jdot @ qd, task_acc) <= 1e-8
        N = damped_pseudo_inverse(s.J).null_space_projector
        assert relative_error(N @ qdd, out.null_space_acceleration) <= 1e-8


def test_subtask_vector_rate_matches_finite_difference_along_motion(model):
    """ġ (used in eq. 4) against (g(q + hq̇, u + hu̇) − g(q − hq̇, u − hu̇))/2h."""
    h = 1e-6
    controller = PostureController(model, "minimize_force")
    objective, k = controller.objective, controller.gains.k
    rng = np.random.default_rng(2)
    for q, qd in random_states(model, 5):
        u, u_rate = random_unit(rng), rng.normal(size=3)
        _, _, g_rate = objective.subtask(model.state(q, qd), u, u_rate, k)
        _, gp, _ = objective.subtask(model.state(q + h * qd, qd), u + h * u_rate, u_rate, k)
        _, gm, _ = objective.subtask(model.state(q - h * qd, qd), u - h * u_rate, u_rate, k)
        assert relative_error(g_rate, (gp - gm) / (2 * h)) <= 1e-6


def test_diagnostics(model, q0):
    controller = PostureController(model)
    x = model.tip_position(q0)
    out = controller.compute(q0, np.zeros(7), x, np.zeros(3), np.zeros(3), [2.0, 0.0, 0.0])
    s = model.state(q0, np.zeros(7))
    assert np.allclose(out.u, [1.0, 0.0, 0.0])
    assert np.isclose(out.force_measure, (s.J.T @ out.u) @ (s.J.T @ out.u))
    assert np.isclose(out.force_transmission_ratio, out.force_measure ** -0.5)
    assert np.isclose(out.effective_mass, 1.0 / (out.u @ s.J @ np.linalg.solve(s.M, s.J.T @ out.u)))
    assert np.isclose(out.sigma_min, np.linalg.svd(s.J, compute_uv=False)[-1])
    assert out.tip_error_norm == 0.0
    # at rest on the desired point the torque is the gravity torque plus the sub-task term
    N = damped_pseudo_inverse(s.J).null_space_projector
    assert np.allclose(out.subtask_error, N @ out.subtask_vector)


def test_torque_is_saturated_at_effort_limits(model, q0):
    controller = PostureController(model)
    far = model.tip_position(q0) + np.array([0.3, 0.3, -0.3])
    out = controller.compute(q0, np.zeros(7), far, np.zeros(3), np.zeros(3), [1, 0, 0])
    limit = model.limits.effort
    assert np.any(out.saturated)
    assert np.all(np.abs(out.tau) <= limit)
    assert np.allclose(out.tau[out.saturated], np.sign(out.tau_unsaturated[out.saturated]) * limit[out.saturated])


@pytest.mark.parametrize("kwargs, match", [
    (dict(q=np.full(7, np.nan)), "q must be finite"),
    (dict(q=np.zeros(6)), "7 elements"),
    (dict(qd=[0, 0, 0, 0, 0, 0, np.inf]), "qdot must be finite"),
    (dict(u=[0.0, 0.0, 0.0]), "non-zero"),
    (dict(u=[np.nan, 0.0, 0.0]), "finite"),
    (dict(u=[1.0, 0.0]), "3 elements"),
    (dict(x_desired=[np.nan, 0, 0]), "x_desired"),
    (dict(u_rate=[np.inf, 0, 0]), "u_rate"),
])
def test_bad_input_is_a_clear_value_error(model, q0, kwargs, match):
    controller = PostureController(model)
    args = dict(q=q0, qd=np.zeros(7), x_desired=model.tip_position(q0), xd_desired=np.zeros(3),
                xdd_desired=np.zeros(3), u=[1.0, 0.0, 0.0], u_rate=None)
    args.update(kwargs)
    with pytest.raises(InvalidInput, match=match):
        controller.compute(**args)


def test_bad_configuration_is_refused(model):
    with pytest.raises(UnknownObjective):
        PostureController(model, "fastest")
    with pytest.raises(InvalidInput, match="compensation"):
        PostureController(model, compensation="none")
    controller = PostureController(model)
    before = controller.gains
    with pytest.raises(InvalidInput, match="kp"):
        controller.set_gains(Gains(kp=-1.0))
    with pytest.raises(InvalidInput, match="k "):
        controller.set_gains(Gains(k=float("nan")))
    assert controller.gains == before

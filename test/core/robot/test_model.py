"""ArmModel / ArmState against independent computations: finite differences and Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.errors import InvalidInput, ModelError
from core_sampling import random_states, random_unit, relative_error

H = 1e-6  # central-difference step [rad] / [s]


def test_jacobian_matches_finite_differences(model):
    for q, qd in random_states(model, 10):
        J = model.state(q, qd).J
        J_fd = np.column_stack([(model.tip_position(q + H * e) - model.tip_position(q - H * e)) / (2 * H)
                                for e in np.eye(model.n)])
        assert relative_error(J, J_fd) <= 1e-6


def test_jacobian_rate_matches_finite_difference_along_motion(model):
    for q, qd in random_states(model, 10, seed=1):
        Jdot = model.state(q, qd).Jdot
        Jp = model.state(q + H * qd, qd).J
        Jm = model.state(q - H * qd, qd).J
        assert relative_error(Jdot, (Jp - Jm) / (2 * H)) <= 1e-6


def test_position_hessian_matches_finite_differences_and_pinocchio_jacobian_rate(model):
    """H from the closed form z_i × J_k against central differences of J, and contracted with
    q̇ against Pinocchio's J̇ (Σ_k H[i, k] q̇_k = ∂J_i/∂q · q̇ = J̇_i, by the symmetry of H)."""
    for q, qd in random_states(model, 5, seed=2):
        state = model.state(q, qd)
        H_ours = state.position_hessian()          # H[i, k, :] = ∂²x/∂q_i∂q_k
        for i, e in enumerate(np.eye(model.n)):
            dJ = (model.state(q + H * e, qd).J - model.state(q - H * e, qd).J) / (2 * H)
            assert np.abs(H_ours[i].T - dJ).max() <= 1e-6 * max(np.abs(dJ).max(), 1e-3)
        assert relative_error(np.einsum("ikc,k->ci", H_ours, qd), state.Jdot) <= 1e-10


def test_hessian_contraction_and_its_rate(model):
    rng = np.random.default_rng(3)
    for q, qd in random_states(model, 5, seed=3):
        u, u_rate = random_unit(rng), rng.normal(size=3)
        state = model.state(q, qd)
        S = state.hessian_contraction(u)
        assert np.allclose(S, state.position_hessian() @ u, atol=1e-12)
        assert np.allclose(S, S.T)
        Sp = model.state(q + H * qd, qd).hessian_contraction(u + H * u_rate)
        Sm = model.state(q - H * qd, qd).hessian_contraction(u - H * u_rate)
        S_again, S_rate = state.hessian_contraction_with_rate(u, u_rate)
        assert np.array_equal(S_again, S)
        assert relative_error(S_rate, (Sp - Sm) / (2 * H)) <= 1e-6


def test_dynamics_terms_match_pinocchio(model):
    data = model.model.createData()
    for q, qd in random_states(model, 5, seed=4):
        state = model.state(q, qd)
        assert np.allclose(state.M, state.M.T)
        assert np.allclose(state.M, _full_mass(model, q))
        assert np.allclose(state.M_inv @ state.M, np.eye(model.n), atol=1e-9)
        assert np.allclose(state.nonlinear, pin.rnea(model.model, data, q, qd, np.zeros(model.n)))
        assert np.allclose(state.gravity, pin.rnea(model.model, data, q, np.zeros(model.n), np.zeros(model.n)))


def _full_mass(model, q):
    """M column by column from RNEA: M e_i = rnea(q, 0, e_i) − g(q) (independent of CRBA)."""
    data = model.model.createData()
    zero = np.zeros(model.n)
    g = pin.rnea(model.model, data, q, zero, zero)
    return np.column_stack([pin.rnea(model.model, data, q, zero, e) - g for e in np.eye(model.n)])


def test_inertia_derivative_quadratic_matches_finite_differences(model):
    rng = np.random.default_rng(5)
    for q, _ in random_states(model, 3, seed=5):
        lam = rng.normal(size=model.n)
        ours = model.inertia_derivative_quadratic(q, lam)
        fd = [(lam @ _full_mass(model, q + H * e) @ lam - lam @ _full_mass(model, q - H * e) @ lam) / (2 * H)
              for e in np.eye(model.n)]
        assert relative_error(ours, fd) <= 1e-6


def test_q0_tip_and_stretched_singularity(model, q0):
    assert np.allclose(model.tip_position(q0), [-0.4958, 0.0, 0.7270], atol=1e-4)
    J = model.state(np.zeros(model.n), np.zeros(model.n)).J
    assert np.linalg.matrix_rank(J, tol=1e-9) == 1


@pytest.mark.parametrize("q", [np.zeros(6), np.full(7, np.nan), [0, 0, 0, 0, 0, 0, np.inf], "abc"])
def test_bad_state_is_a_clear_value_error(model, q):
    with pytest.raises(InvalidInput):
        model.state(q, np.zeros(7))
    assert issubclass(InvalidInput, ValueError)


def test_missing_urdf_and_frame_are_model_errors(tmp_path):
    with pytest.raises(ModelError, match="not found"):
        ArmModel(tmp_path / "missing.urdf")
    with pytest.raises(ModelError, match="frame"):
        ArmModel(tip_frame="no_such_frame")


def test_state_in_a_rotated_base_frame(model, tmp_path):
    """With the arm's base frame turned and shifted against the world, every Cartesian
    quantity of the state is the world one expressed in that frame: x_b = Rᵀ(x − p), J_b = RᵀJ."""
    urdf = model.urdf_path.read_text().replace(
        '<origin xyz="0 0 0.14" rpy="0 0 0"/>', '<origin xyz="0.1 -0.2 0.14" rpy="0.3 -0.2 0.9"/>')
    assert urdf != model.urdf_path.read_text()
    path = tmp_path / "rotated.urdf"
    path.write_text(urdf)
    world = ArmModel(path, base_frame="arm_podest_link")    # fixed at the world origin
    based = ArmModel(path)                                    # arm_base_link, rotated
    data = world.model.createData()
    pin.framesForwardKinematics(world.model, data, np.zeros(world.n))
    base = data.oMf[world.model.getFrameId("arm_base_link")]
    R, p = base.rotation, base.translation
    assert not np.allclose(R, np.eye(3))
    for q, qd in random_states(world, 4):
        w, b = world.state(q, qd), based.state(q, qd)
        assert np.allclose(b.x, R.T @ (w.x - p), atol=1e-12)
        assert np.allclose(based.tip_position(q), b.x, atol=1e-12)
        for name in ("J", "Jdot", "axes", "axes_rate"):
            assert np.allclose(getattr(b, name), R.T @ getattr(w, name), atol=1e-12), name
        assert np.array_equal(b.M, w.M) and np.array_equal(b.nonlinear, w.nonlinear)

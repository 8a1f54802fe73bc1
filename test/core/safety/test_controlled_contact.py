"""The controller-aware contact force (core/safety/controlled_contact.py) against its closed
form's independent checks: the ISO/TS 15066 two-body formula when the gains are zero, a
numerical ODE integration of the same contact, the 1-D model for a contact at the tip."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.safety.body_model import load_body_model, predicted_force
from lwa4_posture_control.core.safety.controlled_contact import (
    HORIZON_PERIODS, channel_inverse_masses, contact_system, controlled_force_factor,
    controlled_peak_force, one_dimensional_peak_force)
from lwa4_posture_control.errors import InvalidInput

GAINS = (400.0, 40.0, 50.0)   # the packaged K_p, K_v, K_N


def ode_peak(a_r, a_n, m_H, k, kp, kv, kn, v):
    """The same contact by adaptive Runge–Kutta integration of the spring-damper equations
    written out directly (arm channels, body, penetration), not through A."""
    def rhs(t, x):
        y_r, yd_r, y_n, yd_n, z, zd = x
        p = v * t + y_r + y_n - z
        force = k * p
        return [yd_r, -kp * y_r - kv * yd_r - a_r * force, yd_n, -kn * yd_n - a_n * force,
                zd, force / m_H]
    inverse_mu = 1.0 / m_H + a_r + a_n
    horizon = HORIZON_PERIODS * 2 * math.pi / math.sqrt(k * inverse_mu)
    t = np.linspace(0.0, horizon, 30001)
    sol = solve_ivp(rhs, (0.0, horizon), np.zeros(6), t_eval=t, rtol=1e-10, atol=1e-13,
                    method="DOP853")
    y_r, _, y_n, _, z, _ = sol.y
    p = v * t + y_r + y_n - z
    opened = np.flatnonzero(p[1:] <= 0.0)
    end = opened[0] + 1 if opened.size else len(t)
    return k * p[:end].max()


@pytest.mark.parametrize("region", ["hands_fingers", "face", "chest", "abdomen"])
def test_zero_gains_give_the_iso_formula(region):
    body = load_body_model().region(region)
    for m_R in (0.4, 3.0, 25.0):
        for a_r_share in (1.0, 0.3):
            a_r, a_n = a_r_share / m_R, (1 - a_r_share) / m_R
            got = controlled_peak_force(a_r, a_n, body.mass, body.stiffness, 0, 0, 0, 0.2)
            assert got == pytest.approx(predicted_force(body, m_R, 0.2), rel=1e-9)


@pytest.mark.parametrize("a_r, a_n, region", [(1 / 3.0, 0.0, "chest"), (0.2, 0.15, "abdomen"),
                                             (0.8, -0.1, "face"), (0.05, 0.02, "lower_legs"),
                                             (2.0, 0.0, "hands_fingers")])
def test_closed_form_matches_an_ode_integration(a_r, a_n, region):
    body = load_body_model().region(region)
    expected = ode_peak(a_r, a_n, body.mass, body.stiffness, *GAINS, 0.3)
    got = controlled_peak_force(a_r, a_n, body.mass, body.stiffness, *GAINS, 0.3)
    assert got == pytest.approx(expected, rel=1e-6)


def test_linear_in_the_approach_speed_and_zero_when_receding():
    body = load_body_model().region("chest")
    one = controlled_peak_force(0.3, 0.05, body.mass, body.stiffness, *GAINS, 1.0)
    assert controlled_peak_force(0.3, 0.05, body.mass, body.stiffness, *GAINS, 0.25) == pytest.approx(0.25 * one, rel=1e-9)
    assert controlled_peak_force(0.3, 0.05, body.mass, body.stiffness, *GAINS, -0.1) == 0.0
    assert controlled_peak_force(0.3, 0.05, body.mass, body.stiffness, *GAINS, 0.0) == 0.0


def test_the_controller_pushes_on_long_soft_contacts():
    """κ > 1 where the contact lasts longer than 1/K_v (chest, abdomen), ≈ 1 for hands."""
    model = load_body_model()
    chest, hand = model.region("chest"), model.region("hands_fingers")
    assert controlled_force_factor(1 / 6.0, 0.0, chest.mass, chest.stiffness, *GAINS) > 1.1
    assert 1.0 <= controlled_force_factor(1 / 6.0, 0.0, hand.mass, hand.stiffness, *GAINS) < 1.01


def test_tip_contact_is_the_one_dimensional_model():
    """w = Jᵀu: the null-space channel vanishes (J N = 0) and a_r = 1/m_R; the 1-D model with
    the controller as spring K_p·m_R and damper K_v·m_R is then the same number."""
    arm = ArmModel()
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.limits.lower, arm.limits.upper) * 0.5
    state = arm.state(q, np.zeros(arm.n))
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    a_r, a_n = channel_inverse_masses(state.J, state.J, u, state.M_inv)
    w = state.J.T @ u
    assert a_r == pytest.approx(float(w @ state.M_inv @ w), rel=1e-9)
    assert abs(a_n) < 1e-9 * a_r
    body = load_body_model().region("chest")
    m_R = 1.0 / a_r
    assert controlled_peak_force(a_r, a_n, body.mass, body.stiffness, *GAINS, 0.2) == pytest.approx(
        one_dimensional_peak_force(m_R, body.mass, body.stiffness, GAINS[0], GAINS[1], 0.2), rel=1e-6)


def test_channels_sum_to_the_inverse_reflected_mass_at_any_point():
    arm = ArmModel()
    rng = np.random.default_rng(4)
    state = arm.state(rng.uniform(arm.limits.lower, arm.limits.upper) * 0.5, np.zeros(arm.n))
    J_c = state.J.copy()
    J_c[:, 4:] = 0.0                       # a point on an earlier link
    J_c[:, :4] += rng.normal(scale=0.05, size=(3, 4))
    u = np.array([0.0, 0.6, 0.8])
    a_r, a_n = channel_inverse_masses(state.J, J_c, u, state.M_inv)
    w = J_c.T @ u
    assert a_r + a_n == pytest.approx(float(w @ state.M_inv @ w), rel=1e-9)


def test_bad_input_is_one_clear_error():
    with pytest.raises(InvalidInput, match="stiffness"):
        contact_system(0.5, 0.0, 40.0, -1.0, *GAINS)
    with pytest.raises(InvalidInput, match="gain K_v"):
        contact_system(0.5, 0.0, 40.0, 25000.0, 400.0, math.nan, 50.0)
    with pytest.raises(InvalidInput, match="inverse masses"):
        contact_system(-1.0, 0.0, 40.0, 25000.0, *GAINS)


def test_monitor_applies_the_correction_within_its_distance_only():
    from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
    from lwa4_posture_control.core.safety.controlled_contact import ControlledPrediction
    arm = ArmModel()
    body_model = load_body_model()
    q = np.deg2rad([0, -25, 0, -35, 0, -10, 0])
    state = arm.state(q, np.linalg.pinv(arm.state(q, np.zeros(arm.n)).J) @ np.array([-0.1, 0, 0]))
    plain = ContactMonitor(arm, body_model)
    controlled = ContactMonitor(arm, body_model, ControlledPrediction(*GAINS, distance=0.3))
    near = BodyPoints.single(state.x + np.array([-0.25, 0.0, 0.0]), 0.15, "chest")
    a, b = plain.evaluate(state, near), controlled.evaluate(state, near)
    assert a.distance < 0.3 and a.controlled_factor == 1.0
    assert b.controlled_factor > 1.01                      # chest: a long, soft contact
    assert b.predicted_force == a.predicted_force          # the ISO value stays
    assert b.predicted_force_controlled == pytest.approx(b.controlled_factor * a.predicted_force)
    a_r, a_n = channel_inverse_masses(state.J, b.jacobian, b.direction, state.M_inv)
    region = body_model.region("chest")
    kappa = controlled_force_factor(a_r, a_n, region.mass, region.stiffness, *GAINS)
    # the motion terms (test_monitor_motion.py) only add: never below the frozen-posture κ
    assert b.controlled_factor >= kappa * (1 - 1e-9)
    assert b.permissible_speed <= a.permissible_speed / kappa * (1 + 1e-9)
    assert b.speed_ratio == pytest.approx(b.approach_speed / b.permissible_speed, rel=1e-12)
    from lwa4_posture_control.interface import CONTACT_NAMES
    assert b.values[CONTACT_NAMES.index("predicted_force_controlled")] == b.predicted_force_controlled
    far = BodyPoints.single(state.x + np.array([-0.8, 0.0, 0.0]), 0.15, "chest")
    c = controlled.evaluate(state, far)
    assert c.distance > 0.3 and c.controlled_factor == 1.0
    assert c.permissible_speed == plain.evaluate(state, far).permissible_speed


@pytest.mark.parametrize("a_r, a_n, region", [(1 / 3.0, 0.0, "chest"), (0.2, 0.15, "abdomen"),
                                             (0.8, -0.1, "face"), (2.0, 0.0, "hands_fingers"),
                                             (1 / 30.0, 0.01, "thighs_knees")])
def test_monitor_kernels_match_the_closed_form(a_r, a_n, region):
    from lwa4_posture_control.core.safety.controlled_contact import channel_kernel, controlled_factor_kernel
    body = load_body_model().region(region)
    fast = controlled_factor_kernel(a_r, a_n, body.mass, body.stiffness, *GAINS)
    assert fast == pytest.approx(controlled_force_factor(a_r, a_n, body.mass, body.stiffness, *GAINS),
                                 rel=1e-12)
    assert fast == pytest.approx(ode_peak(a_r, a_n, body.mass, body.stiffness, *GAINS, 1.0)
                                 / predicted_force(body, 1.0 / (a_r + a_n), 1.0), rel=1e-6)
    arm = ArmModel()
    state = arm.state(np.deg2rad([10, -25, 5, -35, 0, -10, 0]), np.zeros(arm.n))
    J_c = state.J.copy()
    J_c[:, 5:] = 0.0
    u = np.array([0.6, 0.0, -0.8])
    got = channel_kernel(np.ascontiguousarray(state.J), J_c, u, np.ascontiguousarray(state.M_inv))
    assert got == pytest.approx(channel_inverse_masses(state.J, J_c, u, state.M_inv), rel=1e-9)


#: gains of the grid: the packaged ones, soft, stiff and far beyond any use (substeps), no K_N
GAIN_GRID = ((400.0, 40.0, 50.0), (25.0, 5.0, 5.0), (2500.0, 100.0, 200.0), (1e4, 400.0, 1e3),
             (100.0, 20.0, 0.0))


def test_monitor_kernel_is_the_closed_form_over_a_grid():
    """κ of the per-cycle kernel against the closed form (eigen-decomposition) over every body
    region, reflected masses 0.3-40 kg, task-space shares of the mobility 0-110 % (a_n < 0
    included) and the gains above: never below it by more than rounding (κ too small would
    be unsafe), nor above by more (it is the same number)."""
    from lwa4_posture_control.core.safety.controlled_contact import controlled_factor_kernel
    ratios = []
    for body in load_body_model().regions:
        for m_R in (0.3, 1.0, 3.0, 10.0, 40.0):
            for share in (1.0, 0.7, 0.3, 0.0, 1.1):
                for gains in GAIN_GRID:
                    a_r, a_n = share / m_R, (1.0 - share) / m_R
                    if gains[2] == 0.0 and a_n == 0.0:
                        continue      # a defective A: the eigen-decomposition has no closed form
                    reference = controlled_force_factor(a_r, a_n, body.mass, body.stiffness, *gains)
                    ratios.append(controlled_factor_kernel(a_r, a_n, body.mass, body.stiffness, *gains)
                                  / reference)
    ratios = np.array(ratios)
    assert len(ratios) > 1000 and np.all(np.isfinite(ratios))
    assert ratios.min() >= 1.0 - 1e-11 and ratios.max() <= 1.0 + 1e-11

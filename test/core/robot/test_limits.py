"""Joint-limit avoidance and speed scaling of the self-motion (limits.py)."""

from dataclasses import replace

import numpy as np
import pytest

from lwa4_posture_control.core.control.controller import Gains, PostureController
from lwa4_posture_control.core.offline.experiment import preset, run_experiment
from lwa4_posture_control.core.robot.limits import (LimitSettings, joint_limit_avoidance,
                                                    null_space_speed_scale)
from lwa4_posture_control.core.control.objectives import Objective
from lwa4_posture_control.errors import InvalidInput

OFF = LimitSettings(joint_limit_margin=0.0, joint_limit_gain=0.0, speed_limit_fraction=0.0)


def test_avoidance_is_zero_inside_and_pushes_away_near_limits():
    lower, upper = -np.ones(3), np.ones(3)
    s = LimitSettings(joint_limit_margin=0.2, joint_limit_gain=0.3)
    g, _ = joint_limit_avoidance(np.array([0.0, 0.85, -0.9]), np.zeros(3), lower, upper, s)
    assert g[0] == 0.0 and g[1] < 0.0 and g[2] > 0.0
    g_at_limit, _ = joint_limit_avoidance(np.array([1.0]), np.zeros(1), -np.ones(1), np.ones(1), s)
    assert np.isclose(g_at_limit[0], -0.3 / 0.05)


def test_avoidance_rate_matches_finite_difference():
    rng = np.random.default_rng(0)
    lower, upper = -np.ones(7), np.ones(7)
    s = LimitSettings()
    h = 1e-7
    for _ in range(20):
        q = rng.uniform(-1.1, 1.1, 7)
        qd = rng.normal(size=7)
        if np.any(np.isclose(np.abs(q), 1.0 - s.joint_limit_margin, atol=1e-5)) or np.any(np.isclose(np.abs(q), 1.0, atol=1e-5)):
            continue
        _, rate = joint_limit_avoidance(q, qd, lower, upper, s)
        gp, _ = joint_limit_avoidance(q + h * qd, qd, lower, upper, s)
        gm, _ = joint_limit_avoidance(q - h * qd, qd, lower, upper, s)
        assert np.allclose(rate, (gp - gm) / (2 * h), rtol=1e-5, atol=1e-6)


def test_speed_scale_meets_the_bounds():
    rng = np.random.default_rng(1)
    vmax = np.full(7, 0.4)
    for _ in range(200):
        t = rng.uniform(-0.3, 0.3, 7)
        v = rng.normal(scale=1.0, size=7)
        s, _, exceeds = null_space_speed_scale(t, v, vmax, 0.9)
        assert 0.0 <= s <= 1.0 and not exceeds
        assert np.all(np.abs(t + s * v) <= 0.9 * vmax + 1e-12)
        if s < 1.0:  # and it is the largest such s
            assert np.any(np.abs(t + (s + 1e-6) * v) > 0.9 * vmax)
    s, _, exceeds = null_space_speed_scale(np.full(7, 0.5), np.ones(7), vmax, 0.9)
    assert s == 0.0 and exceeds


class TowardJoint3Limit(Objective):
    """A test objective (pluggable: one class): f = q_3, ascended, drives joint 3 up."""

    name = "toward_joint3_limit"

    def value(self, state, u):
        return float(state.q[2])

    def gradient(self, state, u):
        return np.eye(state.q.size)[2]

    def gradient_rate(self, state, u, u_rate):
        return np.zeros(state.q.size)


def _run_towards_limit(model, limits):
    q0 = np.array(preset("paper").q0)
    q0[2] = 2.7                                   # 0.42 rad below the upper limit
    cfg = preset("paper", duration=6.0, q0=tuple(q0))
    cfg = replace(cfg, controller=cfg.controller.with_changes(trajectory={"type": "setpoint"},
                                                              gains=Gains(400, 40, 50, 0.5), limits=limits))
    controller = PostureController(model, TowardJoint3Limit(), cfg.controller.gains, "paper",
                                   cfg.controller.damping, limits)
    return run_experiment(cfg, model, controller=controller)


def test_self_motion_keeps_joints_inside_their_limits(model):
    upper = model.limits.upper[2]
    without = _run_towards_limit(model, OFF)
    assert without["q"][:, 2].max() > upper                 # the objective alone crosses the limit
    with_avoidance = _run_towards_limit(model, LimitSettings(0.2, 0.3, 0.9))
    assert with_avoidance["q"][:, 2].max() < upper - 0.02   # held inside, short of the limit
    assert with_avoidance["q"][-1, 2] > 2.9                  # ...while the objective still drove it up
    assert np.linalg.norm(with_avoidance["x"] - with_avoidance["x_desired"], axis=1).max() < 1e-3


def test_speed_scaling_bounds_the_commanded_motion(model):
    """An aggressive objective gain: the command keeps within f·q̇_max and the real speeds
    stay far closer to the limits than without scaling."""
    cfg = preset("paper", duration=8.0)
    runs = {}
    for name, limits in (("off", OFF), ("on", LimitSettings(0.2, 0.3, 0.9))):
        c = replace(cfg, controller=cfg.controller.with_changes(objective="maximize_force",
                                                                gains=Gains(400, 40, 50, 10.0), limits=limits))
        runs[name] = run_experiment(c, model)
    frac = {k: (np.abs(v["qd"]) / model.limits.velocity).max() for k, v in runs.items()}
    print("max joint speed / limit with k = 10:", frac)
    assert frac["off"] > 1.4
    assert frac["on"] < 1.15


def test_bad_limit_settings():
    with pytest.raises(InvalidInput, match="speed_limit_fraction"):
        LimitSettings(speed_limit_fraction=1.5)
    with pytest.raises(InvalidInput, match="joint_limit_margin"):
        LimitSettings(joint_limit_margin=-0.1)

"""The acceleration-level saturation of the self-motion's drive (self_motion_limit.py) against
an LP solved by scipy, and its invariance claim on a discrete double integrator."""

import numpy as np
import pytest
from scipy.optimize import linprog

from lwa4_posture_control.core.control.self_motion_limit import (self_motion_drive_scale,
                                                               self_motion_torque_scale)
from lwa4_posture_control.errors import InvalidInput


def _lp_scale(qd, a, brake, drive, kn, vmax, fraction):
    """max s ∈ [0, 1] s.t. |w0_i + s d_i| ≤ max(f vmax_i, |w0_i|) for joints with K_N,i > 0,
    solved as an LP (independent of the kernel's closed form)."""
    rows, rhs = [], []
    for i in np.flatnonzero(kn > 0):
        T = 1.0 / kn[i]
        w0, d = qd[i] + T * (a[i] + brake[i]), T * drive[i]
        bound = max(fraction * vmax[i], abs(w0))
        rows += [[d], [-d]]
        rhs += [bound - w0, bound + w0]
    res = linprog([-1.0], A_ub=np.array(rows), b_ub=np.array(rhs), bounds=[(0.0, 1.0)],
                  method="highs")
    assert res.status == 0
    return res.x[0]


def test_drive_scale_equals_the_lp_optimum():
    rng = np.random.default_rng(3)
    vmax = np.array([2.175] * 4 + [2.61] * 3)
    active = 0
    for _ in range(300):
        qd = rng.uniform(-1.2, 1.2, 7) * vmax
        a, brake, drive = (rng.normal(scale=30.0, size=7) for _ in range(3))
        kn = rng.choice([0.0, 20.0, 50.0], size=7, p=[0.1, 0.3, 0.6])
        s = self_motion_drive_scale(qd, a, brake, drive, kn, vmax, 0.9)
        assert s == pytest.approx(_lp_scale(qd, a, brake, drive, kn, vmax, 0.9), abs=1e-7)
        active += s < 1.0
    assert 50 < active < 300   # both branches exercised


def test_drive_scale_is_one_when_feasible_or_off():
    vmax, kn = np.full(7, 2.0), np.full(7, 50.0)
    small = np.full(7, 0.1)
    assert self_motion_drive_scale(small, small, -small, small, kn, vmax, 0.9) == 1.0
    huge = np.full(7, 1e3)
    assert self_motion_drive_scale(small, small, -small, huge, kn, vmax, 0.0) == 1.0
    # w0 = 0.1, d = 1e3/50 = 20: s = (0.9·2 − 0.1)/20
    assert self_motion_drive_scale(small, small, -small, huge, kn, vmax, 0.9) == pytest.approx(0.085)


def test_saturated_double_integrator_stays_within_the_bound():
    """q̈ = a + B + s D applied for h ≤ 1/K_N keeps |q̇_i| ≤ f q̇_max,i, whatever the drive."""
    rng = np.random.default_rng(4)
    vmax, kn, f, h = np.full(7, 2.0), np.full(7, 50.0), 0.9, 1e-3
    qd, peak, push = np.zeros(7), 0.0, np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0])
    for k in range(2000):
        a = rng.normal(scale=0.5, size=7)          # a slow main task (feasible alone)
        brake = -kn * qd                           # B = −K_N N q̇ with N = I
        drive = push * (1 if k < 1000 else -1) * 400.0 + rng.normal(scale=40.0, size=7)  # violent
        s = self_motion_drive_scale(qd, a, brake, drive, kn, vmax, f)
        qd = qd + h * (a + brake + s * drive)
        assert np.all(np.abs(qd) <= f * vmax + 1e-12)
        peak = max(peak, float(np.max(np.abs(qd) / vmax)))
    assert peak > 0.9 * f      # the drive did push near the bound


def test_bad_input_is_refused():
    with pytest.raises(InvalidInput):
        self_motion_drive_scale(np.zeros(7), np.zeros(6), np.zeros(7), np.zeros(7), np.ones(7),
                                np.ones(7), 0.9)
    with pytest.raises(InvalidInput):
        self_motion_drive_scale(np.full(7, np.nan), np.zeros(7), np.zeros(7), np.zeros(7),
                                np.ones(7), np.ones(7), 0.9)


def _lp_torque_scale(tau0, tau_drive, effort):
    """max s ∈ [0, 1] s.t. |τ₀ + s τ_D| ≤ max(τ_max, |τ₀|), as an LP."""
    bound = np.maximum(effort, np.abs(tau0))
    A = np.concatenate((tau_drive, -tau_drive))[:, None]
    b = np.concatenate((bound - tau0, bound + tau0))
    res = linprog([-1.0], A_ub=A, b_ub=b, bounds=[(0.0, 1.0)], method="highs")
    assert res.status == 0
    return res.x[0]


def test_torque_scale_equals_the_lp_optimum():
    rng = np.random.default_rng(5)
    effort = np.array([87.0] * 4 + [12.0] * 3)
    for _ in range(200):
        tau0 = rng.normal(scale=50.0, size=7)
        tau_drive = rng.normal(scale=60.0, size=7)
        assert self_motion_torque_scale(tau0, tau_drive, effort) == pytest.approx(
            _lp_torque_scale(tau0, tau_drive, effort), abs=1e-7)

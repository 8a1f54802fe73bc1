"""Joint position and speed limits in the self-motion (beyond the paper).

Position limits — an avoidance term added to the sub-task vector g of eq. (3)–(4). For a
joint at distance d from a URDF limit inside the margin m, a = (m − d)/m (0 at the margin,
1 at the limit) and the push away from that limit is

    p(a) = a² / (1 − min(a, 1) + δ),    δ = 0.05,

so g_lim,i = k_lim (p(a_lower) − p(a_upper)) [rad/s]. p is C¹ at the margin and grows to
k_lim/δ = 20 k_lim at the limit, so it dominates any bounded objective gradient before the
limit is reached; its rate ġ_lim follows in closed form from ȧ = ∓q̇/m. N projects it, so it
never disturbs the tip, and the objective keeps working in the other null-space directions.

Speed limits — the null-space velocity target v = N g is scaled by the largest s ∈ [0, 1]
with |t + s v| ≤ f·q̇_max per joint, t = J⁺ẋ_d the main task's joint velocity and
f = ``speed_limit_fraction``. g ← s g and, so that eq. (4) stays consistent,
ġ ← s ġ + ṡ g with ṡ = −(ṫ_j + s v̇_j)/v_j of the active joint j. When the main task alone
needs more than f·q̇_max, ``task_exceeds_speed_limit`` is reported (s is then 0 at most).

``add_joint_limit_avoidance``, ``speed_scale`` and ``speed_scale_rate`` are kernels (jit.py)
of the controller's cycle; the other two functions wrap them for Python callers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..numerics.jit import jit

BARRIER_DELTA = 0.05


@dataclass(frozen=True)
class LimitSettings:
    """Args:
        joint_limit_margin: m [rad], distance from a URDF limit where avoidance starts (0: off).
        joint_limit_gain: k_lim [rad/s], avoidance speed target at the margin's middle scale.
        speed_limit_fraction: f, fraction of the URDF speed limits the commanded motion may use
            (0: no speed scaling).
    """

    joint_limit_margin: float = 0.2
    joint_limit_gain: float = 0.3
    speed_limit_fraction: float = 0.9

    def __post_init__(self):
        for name in ("joint_limit_margin", "joint_limit_gain", "speed_limit_fraction"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InvalidInput(f"parameter {name} must be a finite number >= 0, got {value!r}")
        if self.speed_limit_fraction > 1.0:
            raise InvalidInput("parameter speed_limit_fraction must be in [0, 1], got "
                               f"{self.speed_limit_fraction}")


@jit
def _push(a):
    """p(a) and dp/da for the barrier of the module docstring."""
    if a < 1.0:
        den = 1.0 - a + BARRIER_DELTA
        return a * a / den, (2.0 * a * den + a * a) / (den * den)
    return a * a / BARRIER_DELTA, 2.0 * a / BARRIER_DELTA


@jit
def add_joint_limit_avoidance(q, qd, lower, upper, margin, gain, g, g_rate):
    """g += g_lim [rad/s] and g_rate += ġ_lim [rad/s²] of the position-limit avoidance term."""
    if margin <= 0.0 or gain <= 0.0:
        return
    for i in range(q.shape[0]):
        a_lower = max(margin - (q[i] - lower[i]), 0.0) / margin
        a_upper = max(margin - (upper[i] - q[i]), 0.0) / margin
        if a_lower == 0.0 and a_upper == 0.0:   # outside both margins (the common case)
            continue
        p_lower, dp_lower = _push(a_lower)
        p_upper, dp_upper = _push(a_upper)
        g[i] += gain * (p_lower - p_upper)
        # ȧ_lower = −q̇/m and ȧ_upper = +q̇/m where active (dp = 0 where a = 0)
        g_rate[i] += -gain * qd[i] * (dp_lower + dp_upper) / margin


def joint_limit_avoidance(q, qd, lower, upper, settings: LimitSettings):
    """(g_lim [rad/s], ġ_lim [rad/s²]) of the position-limit avoidance term."""
    q, qd, lower, upper = same_shape_vectors(q, qd, lower, upper)
    g, g_rate = np.zeros_like(q), np.zeros_like(q)
    add_joint_limit_avoidance(q, qd, lower, upper, float(settings.joint_limit_margin),
                              float(settings.joint_limit_gain), g, g_rate)
    return g, g_rate


def same_shape_vectors(*values):
    """Float64 copies of equally long vectors (the kernels index them without bound checks;
    InvalidInput otherwise)."""
    arrays = [np.array(v, dtype=float).reshape(-1) for v in values]
    if len({a.shape for a in arrays}) != 1:
        raise InvalidInput(f"vectors of one length needed, got {[a.size for a in arrays]}")
    return arrays


@jit
def speed_scale(task_velocity, null_velocity, velocity_limit, fraction):
    """(s, active joint j or -1, task_exceeds_limit) of ``null_space_speed_scale``."""
    n = task_velocity.shape[0]
    if fraction <= 0.0:
        return 1.0, -1, False
    feasible, exceeds = True, False
    for i in range(n):
        bound = fraction * velocity_limit[i]
        if abs(task_velocity[i]) + abs(null_velocity[i]) > bound:
            feasible = False
        if abs(task_velocity[i]) > bound:
            exceeds = True
    if feasible:   # s = 1 is feasible
        return 1.0, -1, False
    s, j = math.inf, -1
    for i in range(n):
        v = null_velocity[i]
        if v == 0.0:
            continue
        bound = fraction * velocity_limit[i]
        limit = ((bound if v > 0.0 else -bound) - task_velocity[i]) / v
        if limit < s:
            s, j = limit, i
    if s >= 1.0:
        return 1.0, -1, exceeds
    if s <= 0.0:
        return 0.0, -1, exceeds
    return s, j, exceeds


def null_space_speed_scale(task_velocity, null_velocity, velocity_limit, fraction: float):
    """Largest s ∈ [0, 1] with |task_velocity + s·null_velocity| ≤ fraction·velocity_limit.

    Returns (s, active joint index or -1 when s is not set by a joint's bound,
    task_exceeds_limit). With ``fraction`` 0 scaling is off (1.0, -1, False).
    """
    s, j, exceeds = speed_scale(*same_shape_vectors(task_velocity, null_velocity, velocity_limit),
                                float(fraction))
    return float(s), int(j), bool(exceeds)


@jit
def speed_scale_rate(s, j, task_velocity_rate, null_velocity, null_velocity_rate):
    """ṡ of the active bound j (0 when s is at 0 or 1): −(ṫ_j + s v̇_j)/v_j."""
    if j < 0:
        return 0.0
    return -(task_velocity_rate[j] + s * null_velocity_rate[j]) / null_velocity[j]


@jit
def path_speed_scaling(path_velocity, velocity_limit, fraction):
    """σ_q [1]: the largest path speed scaling in [0, 1] at which the path's own joint velocity
    σ·q̇_path (q̇_path = J⁺x′ [rad/s], x′ = dx/dτ) stays within fraction·velocity_limit per
    joint; 1 with ``fraction`` 0 (scaling off). The speed governor keeps σ* ≤ σ_q (governor.py,
    "The joint speeds"): the null-space scale above can stop the self-motion, not the path.
    It is ``speed_scale`` with no main-task velocity and the path's as the scaled one."""
    return speed_scale(np.zeros_like(path_velocity), path_velocity, velocity_limit, fraction)[0]

"""Joint position and speed limits in the self-motion (beyond the paper; issue #5).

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput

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


def _push(a):
    """p(a) and dp/da for the barrier of the module docstring (elementwise)."""
    inside = a < 1.0
    den = np.where(inside, 1.0 - a, 0.0) + BARRIER_DELTA
    p = a * a / den
    dp = np.where(inside, (2.0 * a * den + a * a) / (den * den), 2.0 * a / den)
    return p, dp


def joint_limit_avoidance(q, qd, lower, upper, settings: LimitSettings):
    """(g_lim [rad/s], ġ_lim [rad/s²]) of the position-limit avoidance term."""
    m, k = settings.joint_limit_margin, settings.joint_limit_gain
    if m <= 0.0 or k <= 0.0:
        zero = np.zeros_like(q)
        return zero, zero
    from_lower, from_upper = q - lower, upper - q
    if from_lower.min() >= m and from_upper.min() >= m:   # every joint outside its margins
        zero = np.zeros_like(q)
        return zero, zero
    a_lower = np.maximum(m - from_lower, 0.0) / m
    a_upper = np.maximum(m - from_upper, 0.0) / m
    p_lower, dp_lower = _push(a_lower)
    p_upper, dp_upper = _push(a_upper)
    g = k * (p_lower - p_upper)
    # ȧ_lower = −q̇/m and ȧ_upper = +q̇/m where active (dp = 0 where a = 0)
    g_rate = -k * qd * (dp_lower + dp_upper) / m
    return g, g_rate


def null_space_speed_scale(task_velocity, null_velocity, velocity_limit, fraction: float):
    """Largest s ∈ [0, 1] with |task_velocity + s·null_velocity| ≤ fraction·velocity_limit.

    Returns (s, active joint index or -1 when s is not set by a joint's bound,
    task_exceeds_limit). With ``fraction`` 0 scaling is off (1.0, -1, False).
    """
    if fraction <= 0.0:
        return 1.0, -1, False
    bound = fraction * velocity_limit
    abs_task = np.abs(task_velocity)
    if (abs_task + np.abs(null_velocity) <= bound).all():   # s = 1 is feasible
        return 1.0, -1, False
    exceeds = bool((abs_task > bound).any())
    with np.errstate(divide="ignore", invalid="ignore"):
        target = np.where(null_velocity > 0, bound, -bound)
        limit = np.where(null_velocity != 0, (target - task_velocity) / null_velocity, np.inf)
    j = int(np.argmin(limit))
    s = float(limit[j])
    if s >= 1.0:
        return 1.0, -1, exceeds
    if s <= 0.0:
        return 0.0, -1, exceeds
    return s, j, exceeds


def speed_scale_rate(s, j, task_velocity_rate, null_velocity, null_velocity_rate) -> float:
    """ṡ of the active bound j (0 when s is at 0 or 1): −(ṫ_j + s v̇_j)/v_j."""
    if j < 0:
        return 0.0
    return float(-(task_velocity_rate[j] + s * null_velocity_rate[j]) / null_velocity[j])

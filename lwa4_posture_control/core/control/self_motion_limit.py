"""Joint speed limits at the acceleration level: saturation of the self-motion's drive.

limits.py scales the self-motion's velocity TARGET N g so that t + s N g stays within
f·q̇_max (t = J⁺ẋ_d). The joint velocity itself follows that target through eq. (4), whose
feed-forward N ġ and gain K_N can carry it past the target when g changes fast (a contact
point switching links, a steep objective gradient on a light, fast arm). This module bounds
the commanded acceleration instead, so the velocity the arm reaches is within the limits.

Eq. (4) splits into a part linear in (g, ġ), the drive D = N ġ − (J⁺J̇J⁺ + J̇⁺) J g + K_N N g,
and the brake B = −K_N N q̇ (it damps the self-motion to rest). With the main task's
acceleration a = J⁺(ẍ_d + K_v ė + K_p e − J̇q̇), the commanded joint acceleration is
q̈ = a + B + s D, s ∈ [0, 1] (s = 1 is eq. (4) as written; scaling D by s is scaling g and ġ
by s, so J·θ̈_N = 0 still holds and the main task stays exact). The velocity predicted one
null-space time constant T_i = 1/K_N,i ahead is

    w_i(s) = q̇_i + T_i (a_i + B_i + s D_i),

and s is the largest value in [0, 1] with |w_i(s)| ≤ max(b_i, |w_i(0)|) for every joint,
b_i = f·q̇_max,i: the drive never takes a predicted joint velocity past its bound, nor further
past it when the main task and the brake already do (then s = 0 there: the self-motion only
brakes, the main task is never sacrificed). Since q̇(t + h) = q̇ + h q̈ is, for a cycle h ≤ T,
a convex combination of q̇ and w, |q̇_i| ≤ b_i stays true from cycle to cycle (exact model,
unsaturated torque). With K_N → ∞ the test reduces to limits.py's on the target. A joint with
K_N,i = 0 has no horizon and sets no bound; f = 0 turns the saturation off (s = 1).

The same rows bound the torque when the controller saturates it: τ(s) = τ₀ + s M D with
τ₀ = M(a + B) + N_c, |τ_i(s)| ≤ max(τ_max,i, |τ₀,i|). Clipping τ joint by joint changes the
acceleration of every joint through M⁻¹ (on a light arm with strong proximal joints, to a
joint velocity several times the limit); shrinking the drive first keeps q̈ = a + B + s D
whenever the main task and the brake alone fit the effort limits.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InvalidInput
from ..numerics.jit import jit
from ..robot.limits import same_shape_vectors


@jit
def shrink_scale(s, c, d, bound):
    """The largest s' ∈ [0, s] with |c + s' d| ≤ max(bound, |c|) (one joint's row)."""
    limit = max(bound, abs(c))
    if abs(c + s * d) <= limit:
        return s
    # the row holds at s' = 0; it is crossed where c + s' d = ±limit, on d's side
    return max(0.0, ((limit if d > 0.0 else -limit) - c) / d)


@jit
def drive_scale(qd, task_acceleration, brake, drive, kn, velocity_limit, fraction):
    """s ∈ [0, 1] of the velocity rows (q̇ [rad/s], a, B, D [rad/s²], K_N [1/s])."""
    if fraction <= 0.0:
        return 1.0
    s = 1.0
    for i in range(qd.shape[0]):
        if kn[i] > 0.0:
            horizon = 1.0 / kn[i]
            s = shrink_scale(s, qd[i] + horizon * (task_acceleration[i] + brake[i]),
                             horizon * drive[i], fraction * velocity_limit[i])
    return s


@jit
def torque_drive_scale(s, torque_without_drive, torque_of_drive, effort_limit):
    """s' ≤ s of the effort rows: |τ₀ + s' M D| ≤ max(τ_max, |τ₀|), τ₀ = M(a + B) + N_c [N·m]."""
    for i in range(effort_limit.shape[0]):
        s = shrink_scale(s, torque_without_drive[i], torque_of_drive[i], effort_limit[i])
    return s


def self_motion_drive_scale(qd, task_acceleration, brake, drive, kn, velocity_limit,
                            fraction: float) -> float:
    """s of the velocity rows, module docstring (checks shapes; the kernel does not)."""
    arrays = same_shape_vectors(qd, task_acceleration, brake, drive, kn, velocity_limit)
    if not all(np.all(np.isfinite(a)) for a in arrays) or not math.isfinite(fraction):
        raise InvalidInput("self-motion drive scale: non-finite input")
    return float(drive_scale(*arrays, float(fraction)))


def self_motion_torque_scale(torque_without_drive, torque_of_drive, effort_limit) -> float:
    """s of the effort rows, module docstring, from s = 1 (checks shapes and values)."""
    arrays = same_shape_vectors(torque_without_drive, torque_of_drive, effort_limit)
    if not all(np.all(np.isfinite(a)) for a in arrays):
        raise InvalidInput("self-motion torque scale: non-finite input")
    return float(torque_drive_scale(1.0, *arrays))

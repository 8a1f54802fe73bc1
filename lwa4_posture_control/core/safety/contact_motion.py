"""The arm's motion during a contact: two terms the frozen-posture predictions leave out
(beyond ISO/TS 15066; docs/contact-validation.md "Motion during the contact").

Both ``body_model.predicted_force`` (F = v_c√(μk)) and ``controlled_contact`` freeze the
posture at the first touch: the contact point moves on at v_c along u_c and its inverse
reflected mass a = wᵀM⁻¹w = 1/m_R (w = J_cᵀu_c) stays. Over a long contact (70–280 ms on
the links near the base, where m_R is large and v_c small while the joints run at their
speed limits) neither holds. Along u_c, exactly (u_c fixed in the world, F ≥ 0 the force on
the arm along −u_c, z the body part's displacement):

    p̈ = b(q, q̇) − (a(q) + 1/m_H)·F,     b = u_cᵀ(J_c q̈₀ + J̇_c q̇)   [m/s²],

with q̈₀ the arm's acceleration without the contact: the free arm's −M⁻¹Cq̇ (zero torque,
gravity off) or, under the posture controller at zero tracking error, J⁺(ẍ_d − J̇q̇) − K_N N q̇
(eq. (2)–(4), objective ``none``). b is the drift of the contact point along u_c (centripetal
and Coriolis terms, the path's curvature as seen from a point off the tip); it is known at
prediction time from (q, q̇, q̈₀). The rate ȧ = 2ẇᵀM⁻¹w − (M⁻¹w)ᵀṀ(M⁻¹w) (ẇ = J̇_cᵀu_c,
Ṁ = C + Cᵀ) is the first-order change of the inverse reflected mass along the motion.

Free arm (1-D, b constant, a(t) = a + ȧt): with ω = √(k/μ), F_ISO = v_c√(μk),
β = b/(ω v_c) and γ = ȧμ/ω,

    F = F_ISO·(β + √(1 + β²) − γ(β I₁(θ*) + I₂(θ*))),   θ* = atan2(1, −β),
    I₁(θ) = θ − ¾ sin θ − ¼θ² sin θ − ¼θ cos θ,   I₂(θ) = ¼θ(sin θ − θ cos θ):

exact in β (p₀ = (b/ω²)(1 − cos ωt) + (v_c/ω) sin ωt peaks at ωt* = θ*), first order in γ
(δp̈ + ω²δp = −ȧkt·p₀ solved by variation of constants, taken at t*: the envelope theorem;
β = 0 gives F_ISO(1 − πγ/8)).
Controlled: the 6-state system of ``controlled_contact`` with b added to p̈ (Ẋ = AX + b e₆),
in closed form through the eigen-decomposition of A (``drift_controlled_peak_force``).

Not a certified safety function: an estimate in simulation.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ...errors import InvalidInput
from .controlled_contact import (HORIZON_PERIODS, SAMPLES_PER_PERIOD, channel_kernel, contact_system,
                                 eigenbasis, inverse3, peak_kernel, propagated_peak_force,
                                 propagator)
from .drift_limit import response_peak, responses, unsafe_speed
from ..numerics.jit import jit
from ..numerics.small_linalg import dot, mat_t_vec, mat_vec

#: bisection steps on ṗ = 0 that refine the bracketed peak of the forced closed form
BISECTION_STEPS = 40


def point_jacobian_and_rate(model, data, joint_id: int, local_point) -> tuple:
    """(p [m], J_c [m/rad], J̇_c [m/(rad·s)]) of the point ``local_point`` [m] fixed in joint
    ``joint_id``'s frame, in the world frame, after ``computeJointJacobiansTimeVariation``."""
    placement = data.oMi[joint_id]
    point = placement.act(np.asarray(local_point, dtype=float))
    J6 = pin.getJointJacobian(model, data, joint_id, pin.LOCAL_WORLD_ALIGNED)
    J6dot = pin.getJointJacobianTimeVariation(model, data, joint_id, pin.LOCAL_WORLD_ALIGNED)
    r = point - placement.translation
    Jw, Jwdot = J6[3:], J6dot[3:]
    r_rate = np.cross(placement.rotation @ data.v[joint_id].angular, r)     # ṙ = ω × r
    J = J6[:3] - _cross_matrix(r) @ Jw
    Jdot = J6dot[:3] - _cross_matrix(r_rate) @ Jw - _cross_matrix(r) @ Jwdot
    return point, J, Jdot


def _cross_matrix(r) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def free_arm_acceleration(model, data, q, qd) -> np.ndarray:
    """q̈₀ = −M⁻¹C(q, q̇)q̇ [rad/s²]: the free arm (zero torque) without gravity."""
    zero = np.zeros(model.nv)
    return pin.aba(model, data, q, qd, zero) - pin.aba(model, data, q, zero, zero)


def controlled_acceleration(model, data, q, qd, tip_frame_id: int, kn: float,
                            tip_acceleration=(0.0, 0.0, 0.0)) -> np.ndarray:
    """q̈₀ = J⁺(ẍ_d − J̇q̇) − K_N N q̇ [rad/s²]: the posture controller's acceleration at zero
    tracking error (eq. (2)–(4), objective ``none``, J⁺ undamped), J the tip's 3×n Jacobian."""
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    Jdot = pin.getFrameJacobianTimeVariation(model, data, tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    J_pinv = np.linalg.pinv(J)
    null = np.eye(model.nv) - J_pinv @ J
    return J_pinv @ (np.asarray(tip_acceleration, dtype=float) - Jdot @ qd) - float(kn) * null @ qd


def commanded_acceleration(positions, times) -> np.ndarray:
    """ẍ_d [m/s²]: the second difference of the last three commanded tip positions x_d [m]
    (3×3, oldest first) at their times [s] (``second_difference_into``)."""
    out = np.empty(3)
    second_difference_into(np.ascontiguousarray(positions, dtype=float),
                           np.ascontiguousarray(times, dtype=float), out)
    return out


@jit
def second_difference_into(positions, times, out):
    """out = ẍ_d [m/s²], the second difference of the three tip positions x_d [m] (rows, oldest
    first) at ``times`` [s]: the acceleration of the middle one (one cycle old at 1 kHz, against
    contacts of 10–100 ms). Zeros where the times do not increase or a value is not finite.
    The session's (``push_command``) and ``lwa4 analyze``'s, from the recorded x_d: the same
    operations, so the contact topic stays a function of the recorded data."""
    h0, h1 = times[1] - times[0], times[2] - times[1]
    finite = h0 > 0.0 and h1 > 0.0
    for c in range(3):
        value = 0.0
        if finite:
            value = 2.0 * ((positions[2, c] - positions[1, c]) / h1
                           - (positions[1, c] - positions[0, c]) / h0) / (h0 + h1)
        out[c] = value
        finite = finite and math.isfinite(value)
    if not finite:
        out[:] = 0.0


@jit
def push_command(positions, times, count, x_d, t, out):
    """Append the cycle's commanded x_d [m] at t [s] to the last three (``positions`` 3×3,
    ``times``, ``count`` of them so far) and write their ``second_difference_into`` ``out``
    (zeros before the third); returns the new count."""
    for r in range(2):
        times[r] = times[r + 1]
        for c in range(3):
            positions[r, c] = positions[r + 1, c]
    times[2] = t
    for c in range(3):
        positions[2, c] = x_d[c]
    count = min(count + 1, 3)
    if count < 3:
        out[:] = 0.0
    else:
        second_difference_into(positions, times, out)
    return count


def motion_terms(model, data, q, qd, qdd, joint_id: int, local_point, normal) -> tuple:
    """(v_c [m/s], b [m/s²], a [1/kg], ȧ [1/(kg·s)]) of the module docstring for the point
    ``local_point`` of joint ``joint_id`` moving along the world unit ``normal`` u_c, with the
    contact-free acceleration q̈₀ = ``qdd``."""
    q, qd, qdd = (np.asarray(v, dtype=float) for v in (q, qd, qdd))
    u = np.asarray(normal, dtype=float)
    u = u / np.linalg.norm(u)
    pin.forwardKinematics(model, data, q, qd, qdd)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    _, J, Jdot = point_jacobian_and_rate(model, data, joint_id, local_point)
    w, w_rate = J.T @ u, Jdot.T @ u
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    mobility = np.linalg.solve(M, w)
    C = pin.computeCoriolisMatrix(model, data, q, qd)
    a = float(w @ mobility)
    a_rate = float(2.0 * w_rate @ mobility - mobility @ (C + C.T) @ mobility)
    b = float(u @ (J @ qdd + Jdot @ qd))
    return float(w @ qd), b, a, a_rate


def _positive(name, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InvalidInput(f"{name} must be a finite number > 0, got {value!r}")
    return value


def drift_peak_force(m_R: float, m_H: float, stiffness: float, approach_speed: float,
                     drift: float, inverse_mass_rate: float = 0.0) -> float:
    """F [N] of the free arm with the drift b [m/s²] and the rate ȧ [1/(kg·s)] of its inverse
    reflected mass (module docstring); b = ȧ = 0 gives the ISO/TS 15066 value."""
    m_R, m_H, k = _positive("m_R [kg]", m_R), _positive("m_H [kg]", m_H), _positive("k [N/m]", stiffness)
    v, b, a_rate = float(approach_speed), float(drift), float(inverse_mass_rate)
    if not all(math.isfinite(x) for x in (v, b, a_rate)):
        raise InvalidInput(f"approach speed, drift and rate must be finite, got {v}, {b}, {a_rate}")
    if not v > 0.0:
        return 0.0
    mu = 1.0 / (1.0 / m_R + 1.0 / m_H)
    omega = math.sqrt(k / mu)
    beta, gamma = b / (omega * v), a_rate * mu / omega
    theta = math.atan2(1.0, -beta)             # ωt* of the drifted peak
    sin, cos = math.sin(theta), math.cos(theta)
    i_drift = theta - 0.75 * sin - 0.25 * theta * theta * sin - 0.25 * theta * cos
    i_speed = 0.25 * theta * (sin - theta * cos)
    return v * math.sqrt(mu * k) * (beta + math.sqrt(1.0 + beta * beta)
                                    - gamma * (beta * i_drift + i_speed))


class ForcedClosedForm:
    """X(t) of Ẋ = AX + b e₆, X(0) = v_c e₆ (``controlled_contact.contact_system``'s A, b the
    drift): X = V(e^{Λt}c + φ(Λ, t)d), c = V⁻¹X(0), d = V⁻¹b e₆, φ = (e^{λt} − 1)/λ (t for
    λ = 0: the null-space channel's free position mode)."""

    def __init__(self, A: np.ndarray, approach_speed: float, drift: float):
        self.eigenvalues, vectors = eigenbasis(A)
        unit = np.zeros(A.shape[0])
        unit[-1] = 1.0
        c = np.linalg.solve(vectors, unit * float(approach_speed))
        d = np.linalg.solve(vectors, unit * float(drift))
        self._zero = np.abs(self.eigenvalues) < 1e-9 * max(1.0, float(np.max(np.abs(self.eigenvalues))))
        safe = np.where(self._zero, 1.0, self.eigenvalues)
        self._p_c, self._p_d = vectors[-2] * c, vectors[-2] * d
        self._safe = safe

    def penetration(self, times) -> tuple[np.ndarray, np.ndarray]:
        """(p [m], ṗ [m/s]) at ``times`` [s]."""
        t = np.asarray(times, dtype=float)[:, None]
        lam = self.eigenvalues[None, :]
        modes = np.exp(t * lam)
        phi = np.where(self._zero[None, :], t, (modes - 1.0) / self._safe[None, :])
        p = modes @ self._p_c + phi @ self._p_d
        rate = (modes * lam) @ self._p_c + modes @ self._p_d
        return np.real(p), np.real(rate)


def _until_open(p: np.ndarray) -> np.ndarray:
    """The samples of p [m] up to and including its first return to ≤ 0 after t = 0."""
    closed = p[1:] > 0.0
    return p if closed.all() else p[:int(np.argmin(closed)) + 2]


def drift_controlled_peak_force(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float,
                                kv: float, kn: float, approach_speed: float, drift: float) -> float:
    """F [N]: the largest k·p(t) of the controlled contact with the drift b [m/s²] (module
    docstring) before the contact opens or within ``HORIZON_PERIODS`` contact periods;
    b = 0 gives ``controlled_contact.controlled_peak_force``."""
    if not approach_speed > 0.0:
        return 0.0
    A = contact_system(a_r, a_n, m_H, stiffness, kp, kv, kn)
    if not math.isfinite(float(drift)):
        raise InvalidInput(f"drift must be finite, got {drift!r}")
    try:
        solution = ForcedClosedForm(A, approach_speed, drift)
    except np.linalg.LinAlgError:     # a defective A (K_N = 0 with a_n = 0): no eigenbasis
        return propagated_peak_force(a_r, a_n, m_H, stiffness, kp, kv, kn, approach_speed, drift)
    k = float(stiffness)
    period = 2.0 * math.pi / math.sqrt(k * (1.0 / m_H + max(a_r + a_n, 0.0)))
    times = np.linspace(0.0, HORIZON_PERIODS * period, int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) + 1)
    p = _until_open(solution.penetration(times)[0])
    best = int(np.argmax(p))
    peak = float(p[best])
    if 0 < best < len(p) - 1:         # a maximum inside the contact: refine on ṗ = 0
        lo, hi = times[best - 1], times[best + 1]
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            if solution.penetration([mid])[1][0] > 0.0:
                lo = mid
            else:
                hi = mid
        peak = max(peak, float(solution.penetration([0.5 * (lo + hi)])[0][0]))
    return k * max(peak, 0.0)


def channel_terms(model, data, q, qd, tip_frame_id: int, joint_id: int, local_point,
                  normal) -> tuple:
    """(a_r, a_n, ȧ_r, ȧ_n) [1/kg, 1/(kg·s)]: ``controlled_contact``'s channel inverse masses
    a_r = (Jw)ᵀG⁻¹(JM⁻¹w), G = JJᵀ (J⁺ undamped), a_n = wᵀM⁻¹w − a_r, and their rates along
    the motion q̇ (the product rule on J, J_c, M with J̇, J̇_c, Ṁ = C + Cᵀ), the tip's J and
    the contact point's J_c in the world frame with the world unit ``normal``."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    u = np.asarray(normal, dtype=float)
    u = u / np.linalg.norm(u)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    Jdot = pin.getFrameJacobianTimeVariation(model, data, tip_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    _, Jc, Jc_dot = point_jacobian_and_rate(model, data, joint_id, local_point)
    w, w_rate = Jc.T @ u, Jc_dot.T @ u
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, q, qd)
    m = np.linalg.solve(M, w)
    m_rate = np.linalg.solve(M, w_rate - (C + C.T) @ m)
    G_inv = np.linalg.inv(J @ J.T)
    G_rate = Jdot @ J.T + J @ Jdot.T
    s, r = J @ w, J @ m
    s_rate, r_rate = Jdot @ w + J @ w_rate, Jdot @ m + J @ m_rate
    a_r = float(s @ G_inv @ r)
    a_total = float(w @ m)
    a_r_rate = float(s_rate @ G_inv @ r + s @ G_inv @ r_rate - s @ G_inv @ G_rate @ G_inv @ r)
    a_total_rate = float(w_rate @ m + w @ m_rate)
    return a_r, a_total - a_r, a_r_rate, a_total_rate - a_r_rate


#: RK4 steps per undamped contact period of ``moving_controlled_peak_force``
RK4_STEPS_PER_PERIOD = 512


def moving_controlled_peak_force(a_r: float, a_n: float, a_r_rate: float, a_n_rate: float,
                                 m_H: float, stiffness: float, kp: float, kv: float, kn: float,
                                 approach_speed: float, drift: float) -> float:
    """F [N]: the controlled contact with the drift b [m/s²] and the channel inverse masses
    varying along the motion, a_r + ȧ_r t and a_n + ȧ_n t (the closed loop linearised about
    the undisturbed motion, its coefficients to first order in t): Ẋ = A(t)X + b e₆ by RK4
    (``RK4_STEPS_PER_PERIOD`` per contact period), the largest k·p before the contact opens
    or within ``HORIZON_PERIODS`` periods, the peak between samples from the parabola
    through the largest sample and its neighbours. With ȧ_r = ȧ_n = 0 it is
    ``drift_controlled_peak_force``'s system."""
    if not approach_speed > 0.0:
        return 0.0
    contact_system(a_r, a_n, m_H, stiffness, kp, kv, kn)          # validates the arguments
    values = (a_r_rate, a_n_rate, drift)
    if not all(math.isfinite(float(x)) for x in values):
        raise InvalidInput(f"rates and drift must be finite, got {values}")
    k, m_H = float(stiffness), float(m_H)
    period = 2.0 * math.pi / math.sqrt(k * (1.0 / m_H + max(a_r + a_n, 0.0)))
    h = period / RK4_STEPS_PER_PERIOD

    def derivative(t, x):
        force = k * x[4]
        r = -kp * x[0] - kv * x[1] - (a_r + a_r_rate * t) * force
        n = -kn * x[3] - (a_n + a_n_rate * t) * force
        return np.array((x[1], r, x[3], n, x[5], r + n - force / m_H + drift))

    x = np.zeros(6)
    x[5] = float(approach_speed)
    p = [0.0]
    for i in range(int(HORIZON_PERIODS * RK4_STEPS_PER_PERIOD)):
        t = i * h
        k1 = derivative(t, x)
        k2 = derivative(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = derivative(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = derivative(t + h, x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if x[4] <= 0.0:
            break
        p.append(float(x[4]))
    p = np.asarray(p)
    best = int(np.argmax(p))
    peak = float(p[best])
    if 0 < best < len(p) - 1:
        a, c = p[best - 1], p[best + 1]
        curvature = a - 2.0 * peak + c
        if curvature < 0.0:
            peak -= 0.125 * (a - c) ** 2 / curvature
    return k * max(peak, 0.0)


# --- the contact monitor's prediction with the motion terms (compiled, every cycle) -----------

@jit
def _times(A, x, transpose):
    """A x, or Aᵀx with ``transpose``, as a new vector (``small_linalg``)."""
    out = np.empty(A.shape[1] if transpose else A.shape[0])
    if transpose:
        mat_t_vec(A, x, out)
    else:
        mat_vec(A, x, out)
    return out


@jit
def motion_inputs(J, J_rate, J_c, J_c_rate, u, M_inv, M_rate, qd, tip_acceleration, kn):
    """(ok, ȧ_r, ȧ_n [1/(kg·s)], b [m/s²]) at a contact point, as ``channel_terms`` and
    ``motion_terms`` with ``controlled_acceleration`` (ẍ_d = ``tip_acceleration`` [m/s²], the
    commanded tip acceleration): the tip Jacobian J and J̇ (3×n), the point's J_c and J̇_c
    (3×n) in one frame with the unit u_c and ẍ_d, M⁻¹ and Ṁ = C + Cᵀ (n×n), q̇, K_N [1/s].
    ok False (zeros) where JJᵀ is singular."""
    n = J.shape[1]
    G, G_rate, G_inv = np.zeros((3, 3)), np.zeros((3, 3)), np.empty((3, 3))
    for a in range(3):
        for c in range(3):
            for j in range(n):
                G[a, c] += J[a, j] * J[c, j]
                G_rate[a, c] += J_rate[a, j] * J[c, j] + J[a, j] * J_rate[c, j]
    if not inverse3(G, G_inv):
        return False, 0.0, 0.0, 0.0
    w, w_rate = _times(J_c, u, True), _times(J_c_rate, u, True)
    m = _times(M_inv, w, False)
    m_rate = _times(M_inv, w_rate - _times(M_rate, m, False), False)
    s, r = _times(J, w, False), _times(J, m, False)
    s_rate = _times(J_rate, w, False) + _times(J, w_rate, False)
    r_rate = _times(J_rate, m, False) + _times(J, m_rate, False)
    G_inv_r = _times(G_inv, r, False)
    G_inv_s = _times(G_inv, s, True)
    a_r_rate = (dot(s_rate, G_inv_r) + dot(G_inv_s, r_rate)
                - dot(G_inv_s, _times(G_rate, G_inv_r, False)))
    a_rate = dot(w_rate, m) + dot(w, m_rate)
    # q̈₀ = J⁺(ẍ_d − J̇q̇) − K_N N q̇ with J⁺ = Jᵀ(JJᵀ)⁻¹
    tip = _times(G_inv, _times(J_rate, qd, False) - tip_acceleration, False)
    task = _times(G_inv, _times(J, qd, False), False)
    qdd = -_times(J, tip, True) - kn * (qd - _times(J, task, True))
    return True, a_r_rate, a_rate - a_r_rate, dot(w, qdd) + dot(w_rate, qd)


@jit
def motion_factors(J, J_rate, J_c, J_c_rate, u, M_inv, M_rate, qd, tip_acceleration, m_H, k, kp,
                   kv, kn, v_c, v_max, with_force):
    """(force factor, limit factor) [1], both ≥ max(1, κ) (``controlled_factor``): the
    monitor's controller-aware prediction with the motion terms (docs/contact-validation.md
    "The monitor's prediction with the motion"). The drift b enters the propagator exactly
    (``controlled_contact.peak_kernel``); the channel masses are taken at t_e = t*/2, half
    the frozen contact's peak time (for the free arm the first-order result F_ISO(1 − πγ/8)).
    The force factor is F/F_ISO at v_c (κ where v_c ≤ 0: F_ISO = 0). The limit factor is the
    governor's: v_max/factor = min(v_max/κ, v*), v* the lowest speed at which the peak with
    the drift passes F_T (``drift_limit.unsafe_speed``: every slower approach stays below
    it); inf where the drift alone passes F_T (v* = 0: no speed is safe). Both come from the
    two unit responses of the masses' system, propagated once (``drift_limit``).
    ``with_force`` False: the force factor is not computed (NaN), for a caller that reads only
    the limit (the governor's rows, constraint_rows.py); the limit factor is the same to the
    last bit. v_max [m/s] is the ISO one; arguments as ``motion_inputs``."""
    a_r, a_n = channel_kernel(J, J_c, u, M_inv)
    if not a_r + a_n > 0.0:
        return (1.0 if with_force else math.nan), 1.0
    kappa, peak_time = peak_kernel(a_r, a_n, m_H, k, kp, kv, kn, 0.0)
    base = max(1.0, kappa)
    ok, a_r_rate, a_n_rate, drift = motion_inputs(J, J_rate, J_c, J_c_rate, u, M_inv, M_rate, qd,
                                                  tip_acceleration, kn)
    if not (ok and math.isfinite(a_r_rate) and math.isfinite(a_n_rate) and math.isfinite(drift)):
        return (base if with_force else math.nan), base
    omega = math.sqrt(k * (1.0 / m_H + a_r + a_n))
    t_e = 0.5 * peak_time / omega
    a_r_e, a_n_e = a_r + a_r_rate * t_e, a_n + a_n_rate * t_e
    if not a_r_e + a_n_e > 0.0:
        a_r_e, a_n_e = a_r, a_n
    if drift == 0.0 and a_r_e == a_r and a_n_e == a_n:          # at rest: nothing moves
        return (base if with_force else math.nan), base
    omega_e = math.sqrt(k * (1.0 / m_H + a_r_e + a_n_e))
    coefficients, P, h, substeps = propagator(a_r_e, a_n_e, m_H, k, kp, kv, kn)
    speed, drift_response = responses(int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) * substeps)
    c = drift / omega_e                       # the drift as a speed [m/s]: ω_e p = v p_v + c p_b
    cap = v_max / base                        # the frozen κ's speed: the limit is never above it
    v_star, filled = unsafe_speed(speed, drift_response, P, 0, coefficients, h, substeps, c,
                                  v_max * omega_e / omega, cap)
    limit = (base if v_star >= cap else v_max / v_star) if v_star > 0.0 else math.inf
    if not with_force:
        return math.nan, limit
    if not v_c > 0.0:
        return base, limit
    peak = response_peak(speed, drift_response, P, filled, coefficients, h, substeps, v_c, c)[0]
    force = max(base, peak * omega / (omega_e * v_c))
    return (force if math.isfinite(force) else base), limit

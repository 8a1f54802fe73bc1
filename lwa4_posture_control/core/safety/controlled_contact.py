"""The peak transient contact force with the arm under its posture controller (beyond
ISO/TS 15066; DESIGN.md "Validation against simulated collisions"; docs/contact-validation.md).

The ISO/TS 15066 two-body model (``body_model.predicted_force``) takes the arm as a free mass
m_R [kg] hitting the body region (mass m_H [kg], stiffness k [N/m]) at v_c [m/s]:
F = v_c√(μk). Under the posture controller the arm is not free: the trajectory is held
through the contact and eq. (2)–(4) push on while the contact point is held back.

Linearised closed loop. Let δq be the arm's deviation from its undisturbed motion during the
contact (M, J, J_c frozen over the contact; the objective's g = 0), F ≥ 0 the contact force
on the arm along −u_c at p_c, w = J_cᵀu_c. With e = −Jδq, eq. (2) and (4) give

    δq̈ = −P(K_p δq + K_v δq̇) − K_N N δq̇ − M⁻¹w F,     P = J⁺J, N = I − P.

P and N are complementary orthogonal projectors, so the contact point's displacement along
u_c, y = wᵀδq, splits into a task-space channel y_r = wᵀPδq and a null-space channel
y_n = wᵀNδq, each a scalar system driven by the same F:

    ÿ_r = −K_p y_r − K_v ẏ_r − a_r F,    a_r = wᵀPM⁻¹w   [1/kg]
    ÿ_n = −K_N ẏ_n − a_n F,              a_n = wᵀNM⁻¹w,   a_r + a_n = 1/m_R.

The body part: z̈ = F/m_H; penetration p = v_c t + y_r + y_n − z, F = k p while p > 0. With
X = (y_r, ẏ_r, y_n, ẏ_n, p, ṗ), Ẋ = A X, X(0) = (0, 0, 0, 0, 0, v_c): a linear system with
the closed-form solution X(t) = V e^{Λt} V⁻¹ X(0) (eigen-decomposition of A). The
predicted peak F_ctl is the largest k·p(t) before p first returns to 0 (separation), or
within ``HORIZON_PERIODS`` undamped contact periods 2π/ω (ω = √(k/μ)) while the controller
keeps the contact closed. It is linear in v_c: F_ctl = κ·v_c√(μk).

Special cases: a contact at the tip (w = Jᵀu_c: a_n = 0) is the 1-D model of the arm as a
mass m_R held by a spring K_p·m_R and a damper K_v·m_R to its reference;
K_p = K_v = K_N = 0 gives p = (v_c/ω) sin ωt, hence κ = 1, the ISO value.

Assumptions: the contact is short against the change of posture; the torques stay below the
effort limits; the null-space objective's gradient is not stiffened by the contact (g = 0:
objective ``none``; with an objective, ∂g/∂q adds a null-space stiffness that the model
leaves out); J⁺ undamped (away from singularities); frictionless contact, the body region
free to move (not clamped). Not a certified safety function: an estimate in simulation.

The monitor evaluates it every cycle for the pairs within ``pfl_distance``
(``controlled_factor``, inside the contact kernel; ``ControlledPrediction.factor``) with
the compiled kernels ``channel_kernel`` and ``controlled_factor_kernel``: in time ωt and
lengths v_c/ω the system is Ẋ = ÃX with coefficients of order 1 and κ = max p (y_n, which
no other state depends on, left out; a sixth, constant state carries the drift β of
``contact_motion``, which the monitor adds with ``contact_motion.motion_factors``); X is
advanced over the closed form's sample grid by the exact propagator e^{Ãh} (a Taylor
series) and each local maximum refined by the closed form's Newton steps on the Taylor
series at its sample: the closed form's number to rounding without an eigen-decomposition
or complex arithmetic, tested against it over a grid of regions, masses and gains.
The closed form is the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..numerics.jit import jit

#: contact periods 2π/ω scanned for the peak when the contact does not open
HORIZON_PERIODS = 3.0
#: samples per undamped contact period of the grid that brackets the peak
SAMPLES_PER_PERIOD = 64
#: Newton steps on ṗ = 0 from the bracketed peak (quadratic convergence)
NEWTON_STEPS = 8


def _check(name: str, value: float, allow_zero: bool) -> float:
    value = float(value)
    if not (math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)):
        raise InvalidInput(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, "
                           f"got {value!r}")
    return value


def channel_inverse_masses(J, J_c, u_c, M_inv) -> tuple[float, float]:
    """(a_r, a_n) [1/kg] (module docstring) from the tip Jacobian J (3×n), the contact
    point's J_c (3×n) [m/rad], u_c and M⁻¹ [1/(kg·m²)]."""
    J = np.asarray(J, dtype=float)
    w = np.asarray(J_c, dtype=float).T @ np.asarray(u_c, dtype=float)
    mobility = np.asarray(M_inv, dtype=float) @ w
    task = np.linalg.pinv(J) @ (J @ mobility)          # P M⁻¹ w
    a_r = float(w @ task)
    return a_r, float(w @ mobility) - a_r


def contact_system(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float, kv: float,
                   kn: float) -> np.ndarray:
    """The 6×6 matrix A of Ẋ = A X (module docstring); a_r, a_n [1/kg] (a_r + a_n = 1/m_R
    ≥ 0; 0: a contact point that cannot move along u_c), m_H [kg], k [N/m], K_p [1/s²],
    K_v, K_N [1/s]."""
    a_r, a_n = float(a_r), float(a_n)
    if not (math.isfinite(a_r) and math.isfinite(a_n) and a_r + a_n >= 0.0):
        raise InvalidInput(f"inverse masses a_r, a_n must be finite with a_r + a_n >= 0, got {a_r}, {a_n}")
    m_H = _check("body mass m_H [kg]", m_H, False)
    k = _check("stiffness k [N/m]", stiffness, False)
    kp, kv, kn = (_check(name, value, True) for name, value in
                  (("gain K_p [1/s²]", kp), ("gain K_v [1/s]", kv), ("gain K_N [1/s]", kn)))
    A = np.zeros((6, 6))
    A[0, 1] = A[2, 3] = A[4, 5] = 1.0
    A[1, 0], A[1, 1], A[1, 4] = -kp, -kv, -a_r * k
    A[3, 3], A[3, 4] = -kn, -a_n * k
    A[5] = A[1] + A[3]
    A[5, 4] -= k / m_H
    return A


#: condition number of the eigenvectors above which A counts as defective (no closed form)
MAX_EIGENVECTOR_CONDITION = 1e10


def eigenbasis(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Λ, V) of A; ``np.linalg.LinAlgError`` where A is defective (K_N = 0 with a_n = 0: a
    Jordan block, V singular to rounding)."""
    eigenvalues, vectors = np.linalg.eig(A)
    if not np.linalg.cond(vectors) <= MAX_EIGENVECTOR_CONDITION:
        raise np.linalg.LinAlgError("defective contact system: no eigenbasis")
    return eigenvalues, vectors


class ClosedForm:
    """X(t) = V e^{Λt} V⁻¹ X(0) of one contact (X(0) = (0, …, 0, v_c)); p is X[4]."""

    def __init__(self, A: np.ndarray, approach_speed: float):
        self.eigenvalues, vectors = eigenbasis(A)
        start = np.zeros(A.shape[0])
        start[-1] = float(approach_speed)
        coefficients = np.linalg.solve(vectors, start)
        self._p = vectors[-2] * coefficients
        self._rate = vectors[-1] * coefficients

    def penetration(self, times) -> tuple[np.ndarray, np.ndarray]:
        """(p(t) [m], ṗ(t) [m/s]) at ``times`` [s]."""
        modes = np.exp(np.outer(np.asarray(times, dtype=float), self.eigenvalues))
        return np.real(modes @ self._p), np.real(modes @ self._rate)

    def peak_between(self, lo: float, hi: float) -> float:
        """p [m] at the root of ṗ in [lo, hi] [s] (ṗ(lo) > 0 ≥ ṗ(hi)): Newton steps on the
        closed form (p̈ = Re Σ λ·(ṗ's mode)), bisection where a step leaves the bracket."""
        t = 0.5 * (lo + hi)
        for _ in range(NEWTON_STEPS):
            modes = np.exp(self.eigenvalues * t)
            rate = float(np.real(modes @ self._rate))
            if rate > 0.0:
                lo = t
            else:
                hi = t
            slope = float(np.real(modes @ (self.eigenvalues * self._rate)))
            step = t - rate / slope if slope < 0.0 else 0.5 * (lo + hi)
            t = step if lo <= step <= hi else 0.5 * (lo + hi)
        return float(np.real(np.exp(self.eigenvalues * t) @ self._p))


def controlled_peak_force(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float,
                          kv: float, kn: float, approach_speed: float) -> float:
    """F_ctl [N]: the largest k·p(t) of the linearised controlled contact (module docstring)
    for an approach at v_c [m/s] (0 for v_c ≤ 0)."""
    if not approach_speed > 0.0:
        return 0.0
    A = contact_system(a_r, a_n, m_H, stiffness, kp, kv, kn)
    try:
        solution = ClosedForm(A, approach_speed)
    except np.linalg.LinAlgError:     # a defective A (K_N = 0 with a_n = 0): no eigenbasis
        return propagated_peak_force(a_r, a_n, m_H, stiffness, kp, kv, kn, approach_speed)
    k = float(stiffness)
    period = 2.0 * math.pi / math.sqrt(k * (1.0 / m_H + max(a_r + a_n, 0.0)))
    times = np.linspace(0.0, HORIZON_PERIODS * period, int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) + 1)
    p, rate = solution.penetration(times)
    opened = np.flatnonzero(p[1:] <= 0.0)
    end = opened[0] + 1 if opened.size else len(times) - 1
    best = int(np.argmax(p[:end + 1]))
    peak = float(p[best])
    if 0 < best < end and rate[best - 1] > 0.0 >= rate[best + 1]:
        peak = max(peak, solution.peak_between(times[best - 1], times[best + 1]))
    return k * max(peak, 0.0)


def propagated_peak_force(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float,
                          kv: float, kn: float, approach_speed: float, drift: float = 0.0) -> float:
    """F [N] of ``controlled_peak_force`` (with the drift b [m/s²] of ``contact_motion``) by the
    monitor's propagator (``peak_kernel``), which needs no eigenbasis: the reference where the
    closed form has none; arguments validated by ``contact_system`` first."""
    contact_system(a_r, a_n, m_H, stiffness, kp, kv, kn)
    if not (approach_speed > 0.0 and float(a_r) + float(a_n) > 0.0):
        return 0.0 if not approach_speed > 0.0 else float(approach_speed) * math.sqrt(
            float(m_H) * float(stiffness))           # a contact point that cannot move along u_c
    omega = math.sqrt(float(stiffness) * (1.0 / float(m_H) + float(a_r) + float(a_n)))
    beta = float(drift) / (omega * float(approach_speed))
    peak = peak_kernel(float(a_r), float(a_n), float(m_H), float(stiffness), float(kp), float(kv),
                       float(kn), beta)[0]
    return float(stiffness) * max(peak, 0.0) * float(approach_speed) / omega


def one_dimensional_peak_force(m_R: float, m_H: float, stiffness: float, kp: float, kv: float,
                               approach_speed: float) -> float:
    """F_ctl [N] of the 1-D model (a contact at the tip: a_r = 1/m_R, a_n = 0)."""
    m_R = float(m_R)
    if not m_R > 0.0:
        raise InvalidInput(f"reflected mass m_R must be > 0 kg, got {m_R!r}")
    return controlled_peak_force(1.0 / m_R, 0.0, m_H, stiffness, kp, kv, 0.0, approach_speed)


def controlled_force_factor(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float,
                            kv: float, kn: float) -> float:
    """κ = F_ctl / (v_c√(μk)) [1], independent of v_c (module docstring)."""
    inverse_mu = 1.0 / m_H + max(float(a_r) + float(a_n), 0.0)
    iso = math.sqrt(float(stiffness) / inverse_mu)
    return controlled_peak_force(a_r, a_n, m_H, stiffness, kp, kv, kn, 1.0) / iso


@jit
def inverse3(G, out):
    """out = G⁻¹ (3×3, by cofactors); False (out unset) where |det G| ≤ 1e-18."""
    det = (G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1])
           - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
           + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]))
    if not abs(det) > 1e-18:
        return False
    for a in range(3):
        for b in range(3):
            a1, a2, b1, b2 = (b + 1) % 3, (b + 2) % 3, (a + 1) % 3, (a + 2) % 3
            out[a, b] = (G[a1, b1] * G[a2, b2] - G[a1, b2] * G[a2, b1]) / det
    return True


@jit
def channel_kernel(J, J_c, u, M_inv):
    """(a_r, a_n) [1/kg] as ``channel_inverse_masses``, J⁺ = Jᵀ(JJᵀ)⁻¹ (J full row rank;
    (0, 1/m_R) when JJᵀ is singular: all of the mobility then counts as the null space's)."""
    n = J.shape[1]
    w = np.zeros(n)
    for j in range(n):
        for c in range(3):
            w[j] += J_c[c, j] * u[c]
    mobility = np.zeros(n)
    for i in range(n):
        for j in range(n):
            mobility[i] += M_inv[i, j] * w[j]
    total = 0.0
    for j in range(n):
        total += w[j] * mobility[j]
    G = np.zeros((3, 3))
    for a in range(3):
        for b in range(3):
            for j in range(n):
                G[a, b] += J[a, j] * J[b, j]
    inverse = np.empty((3, 3))
    if not inverse3(G, inverse):
        return 0.0, total
    Jm = np.zeros(3)
    Jw = np.zeros(3)
    for a in range(3):
        for j in range(n):
            Jm[a] += J[a, j] * mobility[j]
            Jw[a] += J[a, j] * w[j]
    a_r = 0.0                          # wᵀJᵀ(JJᵀ)⁻¹J M⁻¹w
    for a in range(3):
        for b in range(3):
            a_r += Jw[a] * inverse[a, b] * Jm[b]
    return a_r, total - a_r


#: the propagator's steps: ‖Ãh‖₁ ≤ MAX_STEP_NORM (``controlled_factor_kernel``)
MAX_STEP_NORM = 0.5
#: Taylor terms of e^{Ãh} and of the refinement's series (remainder < 1e-19 at ‖Ãh‖₁ ≤ 1/2)
TAYLOR_TERMS = 16


#: states of the monitor's kernels: (y_r, ẏ_r, ẏ_n, p, ṗ) and the drift's constant input
STATES = 6


@jit
def _apply(x, coefficients, out):
    """out = Ã x for X = (y_r, ẏ_r, ẏ_n, p, ṗ, s) in time ωt and lengths v_c/ω (y_n, which
    nothing depends on, left out; s = β = b/(ωv_c) the drift on p̈, constant, ``contact_motion``),
    with ``coefficients`` (K_p/ω², K_v/ω, K_N/ω, α_r, α_n, α_H), α = (a_r, a_n, 1/m_H)·μ."""
    out[0] = x[1]
    out[1] = -coefficients[0] * x[0] - coefficients[1] * x[1] - coefficients[3] * x[3]
    out[2] = -coefficients[2] * x[2] - coefficients[4] * x[3]
    out[3] = x[4]
    out[4] = out[1] + out[2] - coefficients[5] * x[3] + x[5]
    out[5] = 0.0


@jit
def polynomial(c, t):
    """Σ c[i] tⁱ (Horner)."""
    total = c[c.shape[0] - 1]
    for i in range(c.shape[0] - 2, -1, -1):
        total = c[i] + total * t
    return total


@jit
def taylor_series(x, coefficients):
    """(Ãⁱx)[3]/i! for i = 0 … TAYLOR_TERMS + 2: the Taylor series of p(t_j + τ) in τ [1/ω]
    about the state x = X(t_j) (``_apply``'s units; exact to rounding for |τ| ≤ h:
    ‖Ãh‖₁ ≤ MAX_STEP_NORM). Linear in x."""
    series = np.empty(TAYLOR_TERMS + 3)
    v, w = x.copy(), np.empty(STATES)
    series[0] = v[3]
    for i in range(1, TAYLOR_TERMS + 3):
        _apply(v, coefficients, w)
        scale = 1.0 / i
        for r in range(STATES):
            v[r] = w[r] * scale
        series[i] = v[3]
    return series


@jit
def series_peak(series, h):
    """(τ, p(τ)) at the root of ṗ in [−h, h] of the ``taylor_series`` p (ṗ(−h) > 0 ≥ ṗ(h)):
    ``peak_time`` on its ṗ and p̈."""
    rate, slope = np.empty(TAYLOR_TERMS + 1), np.empty(TAYLOR_TERMS + 1)
    for i in range(TAYLOR_TERMS + 1):
        rate[i] = (i + 1) * series[i + 1]
        slope[i] = (i + 1) * (i + 2) * series[i + 2]
    t = peak_time(rate, slope, h, 0.0)
    return t, polynomial(series[:TAYLOR_TERMS + 1], t)


@jit
def peak_time(rate, slope, h, start):
    """τ in [−h, h] at the root of the polynomial ``rate`` ṗ (ṗ(−h) > 0 ≥ ṗ(h)), p̈ the
    polynomial ``slope``: Newton steps from ``start`` as ``ClosedForm.peak_between``,
    bisection where a step leaves the bracket."""
    lo, hi, t = -h, h, start
    for _ in range(NEWTON_STEPS):
        value = polynomial(rate, t)
        if value > 0.0:
            lo = t
        else:
            hi = t
        curvature = polynomial(slope, t)
        step = t - value / curvature if curvature < 0.0 else 0.5 * (lo + hi)
        step = step if lo <= step <= hi else 0.5 * (lo + hi)
        if step == t:
            break
        t = step
    return t


@jit
def _refined_peak(x, h, coefficients):
    """p at the root of ṗ within ±h of the sample x = X(t_j) (ṗ(t_j − h) > 0 ≥ ṗ(t_j + h)):
    ``series_peak`` of the ``taylor_series`` p(t_j + τ) = Σ τⁱ/i! (Ãⁱx)[3]."""
    return series_peak(taylor_series(x, coefficients), h)[1]


@jit
def controlled_factor_kernel(a_r, a_n, m_H, k, kp, kv, kn):
    """κ of the linearised controlled contact (``controlled_force_factor``'s number, to rounding;
    a_r + a_n > 0), in the monitor's cycle: ``peak_kernel`` without drift."""
    return peak_kernel(a_r, a_n, m_H, k, kp, kv, kn, 0.0)[0]


@jit
def peak_kernel(a_r, a_n, m_H, k, kp, kv, kn, drift):
    """(largest p [v_c/ω], its time [1/ω]) of the linearised controlled contact with the drift
    β = b/(ωv_c) on p̈ (``contact_motion``; 0: κ, ``controlled_force_factor``'s number to
    rounding; a_r + a_n > 0): X advanced by the exact propagator e^{Ãh} (a Taylor series, h a
    power-of-2 fraction of the reference grid's step 2π/SAMPLES_PER_PERIOD with ‖Ãh‖₁ ≤
    MAX_STEP_NORM), every local maximum of p on that grid refined by Newton steps, the
    contact taken as open where p ≤ 0 at a reference grid sample. The closed form refines
    only the largest sample of its grid, a subset of this one: κ is not below its number but
    by rounding. The time is that of the grid sample next to the peak."""
    coefficients, P, h, substeps = propagator(a_r, a_n, m_H, k, kp, kv, kn)
    return propagated_peak(coefficients, P, h, substeps, drift)


@jit
def propagator(a_r, a_n, m_H, k, kp, kv, kn):
    """(Ã's coefficients, e^{Ãh} (STATES×STATES), h [1/ω], substeps per reference sample) of
    ``peak_kernel``'s system: independent of the drift β, so several β share one
    (``propagated_peak``; ``contact_motion.motion_factors``)."""
    inverse_mu = 1.0 / m_H + max(a_r + a_n, 0.0)
    omega = math.sqrt(k * inverse_mu)
    coefficients = np.array((kp / (omega * omega), kv / omega, kn / omega, a_r / inverse_mu,
                             a_n / inverse_mu, 1.0 / (m_H * inverse_mu)))
    unit, column = np.zeros(STATES), np.empty(STATES)
    norm = 0.0                                   # ‖Ã‖₁: the largest column sum
    for c in range(STATES):
        unit[c] = 1.0
        _apply(unit, coefficients, column)
        unit[c] = 0.0
        total = 0.0
        for r in range(STATES):
            total += abs(column[r])
        norm = max(norm, total)
    substeps = 1
    h = 2.0 * math.pi / SAMPLES_PER_PERIOD
    while norm * h > MAX_STEP_NORM:
        substeps *= 2
        h *= 0.5
    P = np.empty((STATES, STATES))             # e^{Ãh} = Σ (Ãh)ⁱ/i!, column by column
    term = np.empty(STATES)
    for c in range(STATES):
        unit[:] = 0.0
        unit[c] = 1.0
        P[:, c] = unit
        for i in range(1, TAYLOR_TERMS + 1):
            _apply(unit, coefficients, term)
            scale = h / i
            for r in range(STATES):
                unit[r] = term[r] * scale
                P[r, c] += unit[r]
    return coefficients, P, h, substeps


@jit
def propagated_peak(coefficients, P, h, substeps, drift):
    """``peak_kernel``'s (largest p [v_c/ω], its time [1/ω]) for the drift β with the
    ``propagator`` of its system."""
    x0 = x1 = x2 = x3 = 0.0
    x4 = 1.0                                    # X(0): ṗ = v_c
    x5 = drift                                  # the drift's constant input (Ã independent of it)
    before = np.empty(STATES)
    before[5] = drift
    p_before = rate_before = peak = peak_time = 0.0          # p, ṗ two samples back
    p, rate = 0.0, 1.0
    for step in range(1, int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) * substeps + 1):
        b0, b1, b2, b3, b4 = x0, x1, x2, x3, x4
        x0 = ((P[0, 0] * b0 + P[0, 1] * b1) + (P[0, 2] * b2 + P[0, 3] * b3) + P[0, 4] * b4) + P[0, 5] * x5
        x1 = ((P[1, 0] * b0 + P[1, 1] * b1) + (P[1, 2] * b2 + P[1, 3] * b3) + P[1, 4] * b4) + P[1, 5] * x5
        x2 = ((P[2, 0] * b0 + P[2, 1] * b1) + (P[2, 2] * b2 + P[2, 3] * b3) + P[2, 4] * b4) + P[2, 5] * x5
        x3 = ((P[3, 0] * b0 + P[3, 1] * b1) + (P[3, 2] * b2 + P[3, 3] * b3) + P[3, 4] * b4) + P[3, 5] * x5
        x4 = ((P[4, 0] * b0 + P[4, 1] * b1) + (P[4, 2] * b2 + P[4, 3] * b3) + P[4, 4] * b4) + P[4, 5] * x5
        p_last, rate_last = p, rate
        p, rate = x3, x4
        if step > 1 and p_last > p_before and p_last >= p and rate_before > 0.0 >= rate:
            before[0], before[1], before[2], before[3], before[4] = b0, b1, b2, b3, b4
            refined = _refined_peak(before, h, coefficients)
            if refined > peak:
                peak, peak_time = refined, (step - 1) * h
        if p > peak:
            peak, peak_time = p, step * h
        if p <= 0.0 and step % substeps == 0:     # opened at a sample of the reference grid
            break
        p_before, rate_before = p_last, rate_last
    return peak, peak_time


@jit
def controlled_factor(J, J_c, u_c, M_inv, m_H, k, kp, kv, kn):
    """max(1, κ) [1] at a contact point (tip Jacobian J, the point's J_c [m/rad] in one frame
    with u_c; M⁻¹) against a body region (m_H [kg], k [N/m]) under the gains K_p [1/s²],
    K_v, K_N [1/s]: 1 where the point cannot move along u_c (a_r + a_n ≤ 0)."""
    a_r, a_n = channel_kernel(J, J_c, u_c, M_inv)
    if not a_r + a_n > 0.0:
        return 1.0
    return max(1.0, controlled_factor_kernel(a_r, a_n, m_H, k, kp, kv, kn))


@dataclass(frozen=True)
class ControlledPrediction:
    """The controller-aware prediction as the contact monitor applies it: the controller's
    gains K_p [1/s²], K_v, K_N [1/s] (the largest axis of each: per-axis gains are outside
    the model) and the distance [m] within which it is evaluated (the speed governor's
    ``pfl_distance``: farther, no contact can come before the governor acts, and the ISO
    figures stand)."""

    kp: float
    kv: float
    kn: float
    distance: float = 0.3

    @classmethod
    def of(cls, gains, distance: float) -> "ControlledPrediction":
        """From a ``control.controller.Gains`` (scalars or per-axis values)."""
        return cls(float(np.max(gains.kp)), float(np.max(gains.kv)), float(np.max(gains.kn)),
                   float(distance))

    def factor(self, J, J_c, u_c, M_inv, region) -> float:
        """max(1, κ) [1] at a contact point (J, J_c [m/rad] in one frame with u_c; M⁻¹) against
        ``region`` (a ``body_model.BodyRegion``): conservative only."""
        return controlled_factor(J, J_c, u_c, M_inv, region.mass, region.stiffness, self.kp,
                                 self.kv, self.kn)

"""The permissible approach speed of the controlled contact with the drift (beyond ISO/TS 15066;
docs/contact-validation.md "The monitor's prediction with the motion").

The linearised contact of ``controlled_contact`` with the drift b [m/s²] of ``contact_motion``
is linear in its inputs: with τ = ω_e t (ω_e the masses' ``propagator``'s ω) and c = b/ω_e
[m/s], the penetration is

    ω_e·p(τ) = v·p_v(τ) + c·p_b(τ),

p_v the unit response to the approach speed (ṗ(0) = 1) and p_b to the drift (a unit constant
input on p̈), both independent of (v, b). The peak F(v, b) = (k/ω_e)·max p until the contact
opens (p ≤ 0 at a sample of the reference grid) is then a max over time of lines in v: without
the opening positively homogeneous and convex in (v, b), not linear; with it, the contact
opens at a time that depends on (v, b) itself. So the two responses are propagated once
(``extend``, as far as a question needs them) and every speed is a sum of two columns:

- ``response_peak``: ``controlled_contact.propagated_peak``'s peak at one speed v;
- ``unsafe_speed``: v* = inf{v ≥ 0 : F(v, b) > F_T}, the lowest speed at which the peak
  passes F_T, so that every speed below v* is safe (F need not be monotone in v). On the
  sampled responses it is exact in one pass: at step j the contact is still closed for the
  v of an interval (the intersection of v·p_v(τ_r) + c·p_b(τ_r) > 0 over the reference
  samples τ_r < τ_j), and the peak passes F_T at τ_j for the v of a half-line; v* is the
  lowest point of their intersections. Between the samples, the lowest crossing
  v(τ) = (T − c·p_b(τ))/p_v(τ) (T = F_T ω_e/k) is refined at each local minimum of the
  sampled crossings within ``REFINE_WINDOW`` of the best, on the two responses' Taylor series
  (``controlled_contact.taylor_series``): τ_{i+1} the peak of p at v_i, v_{i+1} = v(τ_{i+1}).
  v* = 0 where the drift alone (v → 0) passes F_T: no speed is safe.

Not a certified safety function: an estimate in simulation.
"""

from __future__ import annotations

import math

import numpy as np

from .controlled_contact import (NEWTON_STEPS, STATES, TAYLOR_TERMS, _refined_peak, peak_time,
                                 polynomial, taylor_series)
from ..numerics.jit import jit

#: the sampled crossings refined between samples: local minima within this share of the best
#: (8× the largest gain of a smooth peak between samples 2π/64 apart, 1 − cos(π/64) = 0.12 %)
REFINE_WINDOW = 0.01
#: relative change of the refined crossing at which its iteration stops (quadratic convergence:
#: the next step would change it by ~ its square)
CONVERGED = 1e-9
#: reference samples the responses are extended by at a time (a call per step costs more)
EXTEND_STEPS = 8


@jit
def responses(steps):
    """(p_v, p_b): the two unit responses' states (y_r, ẏ_r, ẏ_n, p, ṗ) at the steps
    0 … ``steps`` of the propagator (rows), step 0 filled: X(0) = e_ṗ and X(0) = 0."""
    speed, drift = np.empty((steps + 1, STATES - 1)), np.empty((steps + 1, STATES - 1))
    speed[0, :] = 0.0
    drift[0, :] = 0.0
    speed[0, 4] = 1.0
    return speed, drift


@jit
def extend(speed, drift, P, filled, upto):
    """Propagate both responses by e^{Ãh} = ``P`` from step ``filled`` to ``upto`` (≤ their
    last row); the drift's unit input is P's last column. Returns the steps now filled."""
    upto = min(upto, speed.shape[0] - 1)
    for step in range(filled + 1, upto + 1):
        for r in range(STATES - 1):
            a, d = 0.0, P[r, STATES - 1]
            for c in range(STATES - 1):
                a += P[r, c] * speed[step - 1, c]
                d += P[r, c] * drift[step - 1, c]
            speed[step, r] = a
            drift[step, r] = d
    return max(filled, upto)


@jit
def _state(speed, drift, step, v, c):
    """The 6-state X(τ_step) of the approach speed v and the drift c (both [m/s])."""
    x = np.empty(STATES)
    for r in range(STATES - 1):
        x[r] = v * speed[step, r] + c * drift[step, r]
    x[STATES - 1] = c
    return x


@jit
def response_peak(speed, drift, P, filled, coefficients, h, substeps, v, c):
    """(max ω_e·p [m/s] until the contact opens, steps filled): ``propagated_peak`` at the
    approach speed v and the drift c = b/ω_e (both [m/s]) on the two responses, which are
    extended as far as the contact stays closed."""
    p_before = rate_before = peak = 0.0
    p, rate = 0.0, v
    for step in range(1, speed.shape[0]):
        if step > filled:
            filled = extend(speed, drift, P, filled, step + EXTEND_STEPS * substeps)
        p_last, rate_last = p, rate
        p = v * speed[step, 3] + c * drift[step, 3]
        rate = v * speed[step, 4] + c * drift[step, 4]
        if step > 1 and p_last > p_before and p_last >= p and rate_before > 0.0 >= rate:
            peak = max(peak, _refined_peak(_state(speed, drift, step - 1, v, c), h, coefficients))
        peak = max(peak, p)
        if p <= 0.0 and step % substeps == 0:     # opened at a sample of the reference grid
            break
        p_before, rate_before = p_last, rate_last
    return peak, filled


@jit
def unsafe_speed(speed, drift, P, filled, coefficients, h, substeps, c, threshold, cap):
    """(v* [m/s], steps filled): the lowest approach speed v ≥ 0 at which the peak ω_e·max p
    passes ``threshold`` T = F_T ω_e/k [m/s] with the drift c = b/ω_e [m/s] (module
    docstring), searched below ``cap`` [m/s] (a caller's bound: ``cap`` where no slower speed
    passes; inf: every speed); 0 where the drift alone passes T."""
    last = speed.shape[0] - 1
    interval = np.empty((2, last + 1))              # the closed contact's v interval per step
    lower, upper = interval[0], interval[1]
    lo, hi, best = 0.0, math.inf, cap
    reached = 0
    for step in range(1, last + 1):
        if not lo < min(hi, best):                 # no v below the best whose contact is closed
            break
        if step > filled:
            filled = extend(speed, drift, P, filled, step + EXTEND_STEPS * substeps)
        reached = step
        a, d = speed[step, 3], c * drift[step, 3]
        lower[step], upper[step] = lo, hi
        # the peak passes T at this step for a·v + d > T; lo < best here, so a candidate
        # improves on best exactly where that holds at some v in [lo, min(hi, best))
        if a > 0.0:
            if threshold - d < min(hi, best) * a:
                best = max(lo, (threshold - d) / a)
        elif lo * a + d > threshold:               # a ≤ 0: it holds from lo on, if at all
            best = lo
        if step % substeps == 0:                   # the contact opens where p ≤ 0 here
            if a > 0.0:
                if -d > lo * a:
                    lo = -d / a
            elif a < 0.0:
                if -d > hi * a:
                    hi = -d / a
            elif not d > 0.0:
                hi = -math.inf
    bound = best * (1.0 + REFINE_WINDOW)
    for step in range(1, reached + 1):             # between the samples: the crossings' minima
        a = speed[step, 3]
        if not (a > 0.0 and threshold - c * drift[step, 3] <= bound * a):
            continue
        x = (threshold - c * drift[step, 3]) / a
        if not (lower[step] < x < upper[step]):
            continue
        if (_crossing(speed, drift, step - 1, c, threshold) < x
                or (step < reached and _crossing(speed, drift, step + 1, c, threshold) < x)):
            continue                               # not a local minimum of the sampled ones
        refined = max(lower[step], _refined_crossing(speed, drift, step, coefficients, h, c,
                                                     threshold, x))
        if refined < upper[step]:
            best = min(best, refined)
    return best, filled


@jit
def _crossing(speed, drift, step, c, threshold):
    """(T − c p_b)/p_v [m/s] at ``step``: the speed whose p reaches T there (inf: none, p_v ≤ 0)."""
    a = speed[step, 3]
    return (threshold - c * drift[step, 3]) / a if a > 0.0 else math.inf


@jit
def _refined_crossing(speed, drift, step, coefficients, h, c, threshold, v):
    """min over |τ − τ_step| ≤ h of (T − c p_b(τ))/p_v(τ) from the sampled crossing v, on the
    responses' Taylor series: τ_{i+1} the peak of v_i p_v + c p_b (Newton on ṗ = 0,
    ``controlled_contact.peak_time``), v_{i+1} = the crossing there (each v_i a crossing at
    some τ, so ≥ the minimum; quadratic convergence)."""
    unit = np.zeros(STATES)
    for r in range(STATES - 1):
        unit[r] = speed[step, r]
    series_v = taylor_series(unit, coefficients)
    for r in range(STATES - 1):
        unit[r] = drift[step, r]
    unit[STATES - 1] = 1.0
    series_b = taylor_series(unit, coefficients)
    terms = TAYLOR_TERMS + 1
    rate, slope = np.empty(terms), np.empty(terms)               # ṗ, p̈ of v·p_v + c·p_b
    p_v, p_b = series_v[:terms], series_b[:terms]
    tau = 0.0
    for iteration in range(NEWTON_STEPS):
        for i in range(terms):
            rate[i] = (i + 1) * (v * series_v[i + 1] + c * series_b[i + 1])
            slope[i] = (i + 1) * (i + 2) * (v * series_v[i + 2] + c * series_b[i + 2])
        if iteration == 0 and not polynomial(rate, -h) > 0.0 >= polynomial(rate, h):
            break                                  # no peak inside: the samples hold it
        tau = peak_time(rate, slope, h, tau)       # from the last peak: it moves little
        a = polynomial(p_v, tau)
        if not a > 0.0:
            break
        crossing = (threshold - c * polynomial(p_b, tau)) / a
        if not crossing < v:
            break
        converged = crossing >= v * (1.0 - CONVERGED)
        v = crossing
        if converged:
            break
    return v


def permissible_speed(a_r: float, a_n: float, m_H: float, stiffness: float, kp: float, kv: float,
                      kn: float, drift: float, force_limit: float) -> float:
    """v* [m/s]: the lowest approach speed at which the controlled contact with the drift b
    [m/s²] (``contact_motion.drift_controlled_peak_force``'s system, channel inverse masses
    a_r, a_n [1/kg]) passes F_T = ``force_limit`` [N] (``unsafe_speed``; 0: the drift alone
    does; inf: no speed does)."""
    from .controlled_contact import HORIZON_PERIODS, SAMPLES_PER_PERIOD, contact_system, propagator
    contact_system(a_r, a_n, m_H, stiffness, kp, kv, kn)          # validates the arguments
    omega = math.sqrt(float(stiffness) * (1.0 / float(m_H) + float(a_r) + float(a_n)))
    coefficients, P, h, substeps = propagator(float(a_r), float(a_n), float(m_H), float(stiffness),
                                              float(kp), float(kv), float(kn))
    speed, drift_response = responses(int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) * substeps)
    return unsafe_speed(speed, drift_response, P, 0, coefficients, h, substeps,
                        float(drift) / omega, float(force_limit) * omega / float(stiffness),
                        math.inf)[0]

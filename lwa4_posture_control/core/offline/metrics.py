"""Run metrics from logged arrays (used by the experiment runner and the bag analysis).

Every function takes plain arrays (one row per control step), so the same numbers can be
recomputed from an offline log or from a recorded bag.
"""

from __future__ import annotations

import math

import numpy as np

TRANSIENT_S = 2.0


def speed_ratio(v_c, v_max) -> np.ndarray:
    """v_c/v_max [1] with the monitor's convention where v_max = 0 (no speed is safe): ±∞ by
    the sign of v_c, so an approach there counts against the bound; never NaN, no warning."""
    v_c, v_max = np.asarray(v_c, dtype=float), np.asarray(v_max, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = v_c / v_max
    return np.where(v_max > 0.0, ratio, np.copysign(np.inf, v_c))


def tracking_metrics(t, q, qd, x, x_desired, subtask_error_norm, objective, force_measure,
                     limits, transient: float = TRANSIENT_S) -> dict:
    """Metrics of one run (docs/design.md ``metrics.json`` keys plus extras).

    Args:
        t: (N,) [s]; q, qd: (N, n) [rad, rad/s]; x, x_desired: (N, 3) [m];
        subtask_error_norm: (N,) ‖ė_N‖ [rad/s]; objective: (N,) objective value;
        force_measure: (N,) uᵀJJᵀu [m²]; limits: ``model.JointLimits``.
    """
    t = np.asarray(t)
    err = np.linalg.norm(np.asarray(x_desired) - np.asarray(x), axis=1)
    after = t >= transient
    speed_fraction = np.abs(qd) / limits.velocity
    margin = np.minimum(q - limits.lower, limits.upper - q)
    phi = 1.0 / np.sqrt(force_measure)
    return {
        "samples": int(t.size),
        "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
        "max_tip_error_m": float(err.max()),
        "rms_tip_error_m": float(np.sqrt(np.mean(err ** 2))),
        "max_tip_error_after_2s_m": float(err[after].max()) if after.any() else float("nan"),
        "max_subtask_error_after_2s": float(np.max(subtask_error_norm[after])) if after.any() else float("nan"),
        "objective_start": float(objective[0]),
        "objective_end": float(objective[-1]),
        "force_measure_start": float(force_measure[0]),
        "force_measure_end": float(force_measure[-1]),
        "phi_start": float(phi[0]),
        "phi_end": float(phi[-1]),
        "max_speed_fraction": float(speed_fraction.max()),
        "max_joint_speed_rad_s": np.abs(qd).max(axis=0).tolist(),
        "min_position_limit_margin_rad": float(margin.min()),
        "samples_over_speed_limit": int(np.count_nonzero((speed_fraction > 1.0).any(axis=1))),
        "samples_outside_position_limits": int(np.count_nonzero((margin < 0).any(axis=1))),
    }


def compare_force_runs(t_min, force_min, t_max, force_max, after: float = 5.0) -> dict:
    """Compare uᵀJJᵀu of a minimisation run against a maximisation run on common samples.

    Returns whether the minimisation run stays higher at every sample after ``after`` [s],
    the smallest margin there and the ratio at the end.
    """
    n = min(len(t_min), len(t_max))
    t = np.asarray(t_min[:n])
    fmin, fmax = np.asarray(force_min[:n]), np.asarray(force_max[:n])
    mask = t >= after
    higher = bool(np.all(fmin[mask] > fmax[mask])) if mask.any() else False
    return {
        "compared_after_s": after,
        "minimize_higher_at_every_sample": higher,
        "min_ratio_after": float(np.min(fmin[mask] / fmax[mask])) if mask.any() else float("nan"),
        "end_ratio": float(fmin[-1] / fmax[-1]),
        "end_force_measure_minimize": float(fmin[-1]),
        "end_force_measure_maximize": float(fmax[-1]),
    }


# --------------------------------------------------------------------------- ISO units

def _max_with_clearance(values: np.ndarray, distance: np.ndarray, mask: np.ndarray):
    """(max of ``values`` over ``mask``, the distance [m] at that sample); NaNs if none."""
    known = mask & ~np.isnan(values)
    if not known.any():
        return math.nan, math.nan
    k = int(np.flatnonzero(known)[np.argmax(values[known])])
    return float(values[k]), float(distance[k])


def contact_maxima(distance, pfl_distance: float, columns: dict) -> dict:
    """The ISO/TS 15066 maxima where they mean something (docs/clamping.md, "Maxima
    where they mean something"): over the samples with the person within ``pfl_distance`` [m], where a
    contact can follow before the speed governor has acted, and, as the secondary figure,
    over every sample with a person; each with the clearance [m] at which it occurred.

    Args:
        distance: (N,) arm ↔ person distance [m], NaN where no person was known.
        columns: {name: (values (N,), unit suffix)}, e.g. {"speed_ratio": (ratio, "")}.
    Returns ``max_<name>_near<unit>``, ``clearance_at_max_<name>_near_m``, ``max_<name><unit>``,
    ``clearance_at_max_<name>_m`` per column, ``pfl_distance_m`` and ``contact_samples_near``.
    """
    distance = np.asarray(distance, dtype=float)
    near = np.nan_to_num(distance, nan=math.inf) <= pfl_distance
    result = {"pfl_distance_m": float(pfl_distance), "contact_samples_near": int(near.sum())}
    for name, (values, unit) in columns.items():
        values = np.asarray(values, dtype=float)
        for suffix, mask in (("_near", near), ("", ~np.isnan(distance))):
            value, clearance = _max_with_clearance(values, distance, mask)
            result[f"max_{name}{suffix}{unit}"] = value
            result[f"clearance_at_max_{name}{suffix}_m"] = clearance
    return result


def compare_clamping(path_time_a, force_a, path_time_b, force_b) -> dict:
    """F_clamp of run a against run b at the same point of the path (the paper's claim in
    ISO units): each sample of a is paired with b's first sample at the same path time τ
    [s] (the trajectory's own time; τ = t while the speed governor is off), within the span
    both cover; pairs where either force is not finite (no person, or no joint carrying the
    force) are left out. Returns ``samples``, ``fraction_of_time_lower`` (share of a's
    samples where a's F_clamp is lower), ``median_change_N`` (median of F_a − F_b) and
    ``median_change_percent`` (median of (F_a − F_b)/F_b, %)."""
    ta, fa = np.asarray(path_time_a, dtype=float), np.asarray(force_a, dtype=float)
    tb, fb = np.asarray(path_time_b, dtype=float), np.asarray(force_b, dtype=float)
    ok_b = np.isfinite(tb) & np.isfinite(fb)
    result = {"samples": 0, "fraction_of_time_lower": math.nan, "median_change_N": math.nan,
              "median_change_percent": math.nan}
    if not ok_b.any():
        return result
    tb, fb = tb[ok_b], fb[ok_b]
    inside = np.isfinite(ta) & np.isfinite(fa) & (ta >= tb[0]) & (ta <= tb[-1])
    if not inside.any():
        return result
    a = fa[inside]
    b = fb[np.minimum(np.searchsorted(tb, ta[inside], side="left"), tb.size - 1)]
    change = a - b
    result.update(samples=int(a.size), fraction_of_time_lower=float(np.mean(a < b)),
                  median_change_N=float(np.median(change)),
                  median_change_percent=float(100.0 * np.median(change / b)) if np.all(b > 0) else math.nan)
    return result


#: the run whose clamping force is compared (the paper's objective) and its references
CLAMPING_RUN, CLAMPING_REFERENCES = "minimize_force", ("none", "maximize_force")


def _objective_of(name: str) -> str:
    return str(name).split("/")[-1]


def clamping_comparison(runs: dict) -> dict | None:
    """``compare_clamping`` of the ``minimize_force`` run against the runs of ``none`` and
    ``maximize_force`` among ``runs`` ({name: (path time (N,) [s], F_clamp (N,) [N])}; a name
    matches by its last ``/`` part); None without such a pair."""
    by_objective = {_objective_of(name): name for name in runs}
    run = by_objective.get(CLAMPING_RUN)
    against = [by_objective[r] for r in CLAMPING_REFERENCES if r in by_objective]
    if run is None or not against:
        return None
    return {"run": run, "against": {other: compare_clamping(*runs[run], *runs[other])
                                    for other in against}}


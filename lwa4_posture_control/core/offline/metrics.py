"""Run metrics from logged arrays (used by the experiment runner and the bag analysis).

Every function takes plain arrays (one row per control step), so the same numbers can be
recomputed from an offline log or from a recorded bag.
"""

from __future__ import annotations

import numpy as np

TRANSIENT_S = 2.0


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

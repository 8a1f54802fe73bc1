"""The metrics table printed by ``lwa4 experiment`` and ``lwa4 analyze`` (one column per run)."""

from __future__ import annotations

import math

#: (label, metrics key, scale for display, format)
ROWS = (
    ("samples", "samples", 1, "{:d}"),
    ("duration [s]", "duration_s", 1.0, "{:.3f}"),
    ("max tip error [mm]", "max_tip_error_m", 1e3, "{:.4f}"),
    ("RMS tip error [mm]", "rms_tip_error_m", 1e3, "{:.4f}"),
    ("max tip error after 2 s [mm]", "max_tip_error_after_2s_m", 1e3, "{:.4f}"),
    ("max ‖ė_N‖ after 2 s [rad/s]", "max_subtask_error_after_2s", 1.0, "{:.4f}"),
    ("objective start", "objective_start", 1.0, "{:.4f}"),
    ("objective end", "objective_end", 1.0, "{:.4f}"),
    ("uᵀJJᵀu start [m²]", "force_measure_start", 1.0, "{:.4f}"),
    ("uᵀJJᵀu end [m²]", "force_measure_end", 1.0, "{:.4f}"),
    ("φ start [1/m]", "phi_start", 1.0, "{:.4f}"),
    ("φ end [1/m]", "phi_end", 1.0, "{:.4f}"),
    ("effective mass start [kg]", "effective_mass_start_kg", 1.0, "{:.3f}"),
    ("effective mass end [kg]", "effective_mass_end_kg", 1.0, "{:.3f}"),
    ("max joint speed / limit", "max_speed_fraction", 1.0, "{:.3f}"),
    ("min joint-limit margin [rad]", "min_position_limit_margin_rad", 1.0, "{:.3f}"),
    ("min σ_min(J) [m]", "min_sigma_min_m", 1.0, "{:.4f}"),
    ("saturated samples", "saturated_samples", 1, "{:d}"),
    # Only from controllers that report them (bags of older controllers lack them).
    ("speed-scaled samples (s < 1)", "speed_scaled_samples", 1, "{:d}"),
    ("task over speed limit samples", "task_over_speed_limit_samples", 1, "{:d}"),
)
#: rows shown only when some run has the key
OPTIONAL_KEYS = {"speed_scaled_samples", "task_over_speed_limit_samples"}


def format_table(metrics: dict, names) -> str:
    """One column per run name; missing or non-finite values print as ``-``."""
    rows = [row for row in ROWS if row[1] not in OPTIONAL_KEYS
            or any(row[1] in metrics[name] for name in names)]
    width = max(len(label) for label, *_ in rows)
    col = max(16, *(len(n) + 2 for n in names))
    lines = [" " * width + "".join(f" {name:>{col}}" for name in names)]
    for label, key, scale, fmt in rows:
        cells = []
        for name in names:
            value = metrics[name].get(key)
            if value is None or (isinstance(value, float) and not math.isfinite(value)):
                text = "-"
            else:
                text = fmt.format(value * scale if scale != 1 else value)
            cells.append(f" {text:>{col}}")
        lines.append(label.ljust(width) + "".join(cells))
    return "\n".join(lines)

"""The metrics table printed by ``lwa4 experiment`` and ``lwa4 analyze`` (one column per run)."""

from __future__ import annotations

import math

from .core.safety.clamping import UNBOUNDED_FACTOR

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


def _figure(m: dict, key: str, fmt: str, unit: str, clearance_key: str,
            unbounded_above: float = math.inf) -> str | None:
    """``value unit at clearance``; None without a value; ``unbounded (> bound unit)`` above
    ``unbounded_above``."""
    value, clearance = m.get(key), m.get(clearance_key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    at = "" if clearance is None or clearance != clearance else f" at {clearance:.3f} m"
    if value > unbounded_above:
        return f"unbounded (> {fmt.format(unbounded_above)}{unit}){at}"
    return f"{fmt.format(value)}{unit}{at}"


def format_contact_maxima(m: dict) -> str:
    """The ISO maxima of one run (``core.offline.metrics.contact_maxima`` keys): within
    pfl_distance first, each at its clearance, then the all-samples ones (secondary). An
    F_clamp above ``clamping.UNBOUNDED_FACTOR``·F_s prints as unbounded (> that force)."""
    parts = {}
    limit = m.get("clamping_force_limit_N")
    # F_clamp beyond UNBOUNDED_FACTOR·F_s: the lever nearly vanishes (clamping.py)
    unbounded = UNBOUNDED_FACTOR * limit if limit is not None and limit == limit else math.inf
    for suffix in ("_near", ""):
        figures = [_figure(m, f"max_speed_ratio{suffix}", "{:.3f}", "", f"clearance_at_max_speed_ratio{suffix}_m"),
                   _figure(m, f"max_predicted_force{suffix}_N", "{:.1f}", " N",
                           f"clearance_at_max_predicted_force{suffix}_m"),
                   _figure(m, f"max_clamping_force{suffix}_N", "{:.0f}", " N",
                           f"clearance_at_max_clamping_force{suffix}_m", unbounded)]
        labels = ("max v_c/v_max", "max F", "max F_clamp")
        parts[suffix] = ", ".join(f"{label} {text}" for label, text in zip(labels, figures) if text)
    limits = []
    if m.get("force_limit_N") is not None:
        limits.append(f"F_T {m['force_limit_N']:.0f} N")
    if m.get("clamping_force_limit_N") is not None:
        limits.append(f"F_s {m['clamping_force_limit_N']:.0f} N")
    near = parts["_near"] or "no sample"
    return (f"within pfl_distance {m.get('pfl_distance_m', math.nan):g} m: {near}"
            + (f" ({', '.join(limits)})" if limits else "") + f"; all samples: {parts[''] or '-'}")


def describe_clamping_comparison(comparison: dict) -> list[str]:
    """Lines: what ``minimize_force`` buys in ISO units against each reference."""
    lines = []
    for other, c in comparison["against"].items():
        if not c["samples"]:
            lines.append(f"clamping force F_clamp {comparison['run']} vs {other}: no common samples")
            continue
        lines.append(f"clamping force F_clamp {comparison['run']} vs {other} (same path time): lower "
                     f"{_number(c['fraction_of_time_lower'], '{:.0f}', 100)} % of the time, median "
                     f"change {_number(c['median_change_N'], '{:+.1f}')} N "
                     f"({_number(c['median_change_percent'], '{:+.1f}')} %)")
    return lines


def _number(value, fmt: str, scale: float = 1.0) -> str:
    """``fmt`` of value·scale, ``-`` for None or NaN (metrics.json writes NaN as null)."""
    return "-" if value is None or value != value else fmt.format(value * scale)

"""The speed governor of a recorded run (core/safety/governor.py; docs/speed-governor.md):
σ and τ from the diagnostics, the lap time, and the ISO/TS 15066 bound checked from the bag.

σ (``speed_scaling``) and τ (``path_time``) are read by name from
/posture_controller/diagnostics (absent from older bags: no governor analysis). The bound
v_c ≤ safety_factor · v_max is checked on the approach speed and permissible speed that
``analysis.contact`` RECOMPUTES from the joint states (not on the controller's own
prediction), at the samples where the governor acts: a fresh person within ``pfl_distance``
and σ recorded. ``safety_factor`` and ``pfl_distance`` are parameters of the controller, not
in the bag: the packaged defaults unless given. The worst margin is reported over all such
samples and over the settled ones (from ``governor.stop_time()`` after each entry into
pfl_distance on, when σ had time to get there). Estimates in simulation, not a certified
safety function.

``lap_comparison`` compares lap times of several runs against the run of objective ``none``
(same governor and person): "at the same ISO limit, the self-motion completes the lap X %
sooner".
"""

from __future__ import annotations

import math

import numpy as np

from ..interface import GOVERNOR_DIAGNOSTICS


def _column(run, rec, name: str):
    from .metrics import align   # here: ``sooner`` serves lwa4 experiment without the bag readers
    if name not in run.diagnostic_names or not len(run.diagnostics):
        return None
    return align(run.diagnostics, rec.stamps)[:, run.diagnostic_names.index(name)]


class GovernorRecord:
    """σ and τ per joint state of ``rec`` (NaN where no diagnostics answered it), and the
    recomputed v_c, v_max, distance of ``crec`` (or None without a person)."""

    def __init__(self, run, rec, crec=None):
        self.t = rec.t
        self.speed_scaling = _column(run, rec, GOVERNOR_DIAGNOSTICS[0])
        self.path_time = _column(run, rec, GOVERNOR_DIAGNOSTICS[1])
        self.crec = crec

    @property
    def available(self) -> bool:
        return self.speed_scaling is not None and self.path_time is not None


def bound_check(t, approach_speed, permissible_speed, distance, safety_factor: float,
                pfl_distance: float, settle_time: float) -> dict:
    """Worst margin [m/s] of v_c ≤ safety_factor·v_max and the largest ratio v_c/(sf·v_max)
    over the samples within pfl_distance, and over the settled ones (``settle_time`` [s]
    after each entry excluded); ``samples`` counts both; ``max_speed_ratio_near`` the largest
    v_c/v_max within pfl_distance; ``held``: the settled ratio within ``BOUND_TOLERANCE`` of 1
    and v_c ≤ v_max at every sample within pfl_distance."""
    near = np.nan_to_num(distance, nan=math.inf) <= pfl_distance
    result = {"samples": int(near.sum()), "safety_factor": safety_factor,
              "pfl_distance_m": pfl_distance}
    if not near.any():
        return result
    entries = np.flatnonzero(near & ~np.concatenate(([False], near[:-1])))
    settled = near.copy()
    for k in entries:
        settled[k:np.searchsorted(t, t[k] + settle_time)] = False
    budget = safety_factor * permissible_speed
    for label, mask in (("", near), ("settled_", settled)):
        if mask.any():
            margin = budget[mask] - approach_speed[mask]
            worst = int(np.argmin(margin))
            result[f"{label}worst_margin_m_s"] = float(margin[worst])
            result[f"{label}worst_margin_t_s"] = float(t[mask][worst])
            result[f"{label}max_ratio"] = float(np.max(approach_speed[mask] / budget[mask]))
    result["settled_samples"] = int(settled.sum())
    result["max_speed_ratio_near"] = float(np.max(approach_speed[near] / permissible_speed[near]))
    from ..core.safety.governor import BOUND_TOLERANCE
    # the two claims of docs/clamping.md: v_c ≤ sf·v_max once settled (within the controller's tracking
    # tolerance) and v_c ≤ v_max at every sample within pfl_distance
    result["held"] = bool(result.get("settled_max_ratio", math.inf) <= 1.0 + BOUND_TOLERANCE
                          and result["max_speed_ratio_near"] <= 1.0)
    return result


def governor_metrics(record: GovernorRecord, lap: float, safety_factor: float,
                     pfl_distance: float) -> dict | None:
    """Lap time (first t with τ ≥ ``lap`` [s]), min σ and the bound check; None without σ."""
    from ..core.safety.governor import stop_time
    if not record.available:
        return None
    sigma, tau = record.speed_scaling, record.path_time
    ok = np.isfinite(tau)
    reached = np.flatnonzero(ok & (np.nan_to_num(tau) >= lap - 1e-9))
    result = {"lap_s": lap, "lap_time_s": float(record.t[reached[0]]) if reached.size else math.nan,
              "min_speed_scaling": float(np.nanmin(sigma)),
              "end_path_time_s": float(tau[ok][-1]) if ok.any() else math.nan,
              "time_below_full_speed_s": float(np.count_nonzero(np.nan_to_num(sigma, nan=1.0) < 1.0)
                                               * np.median(np.diff(record.t))) if record.t.size > 1 else 0.0}
    crec = record.crec
    if crec is not None:
        result["bound"] = bound_check(crec.t, crec.column("approach_speed"),
                                      crec.column("permissible_speed"), crec.column("distance"),
                                      safety_factor, pfl_distance, stop_time())
    return result


def lap_comparison(metrics: dict, baseline: str = "none") -> dict | None:
    """{run: lap time, ratio baseline/run, % sooner} against the run whose name contains
    ``baseline`` (e.g. ``none``); None if there is no such run or fewer than two laps."""
    laps = {name: m["governor"]["lap_time_s"] for name, m in metrics.items()
            if isinstance(m, dict) and m.get("governor")}
    base = next((name for name in laps if baseline in name.split("/")[-1]), None)
    if base is None or len(laps) < 2 or not math.isfinite(laps[base]):
        return None
    result = {"baseline": base, "baseline_lap_time_s": laps[base], "runs": {}}
    for name, lap in laps.items():
        if name != base:
            result["runs"][name] = {"lap_time_s": lap, "lap_time_ratio": laps[base] / lap,
                                    "percent_sooner": 100.0 * (laps[base] - lap) / laps[base]}
    return result


def describe_governor(m: dict) -> list[str]:
    lap = m["lap_time_s"]
    lines = [f"  speed governor: lap of {m['lap_s']:g} s {'not completed' if lap != lap else f'in {lap:.2f} s'}"
             f" (τ at the end {m['end_path_time_s']:.2f} s), min σ {m['min_speed_scaling']:.3f}, "
             f"σ < 1 for {m['time_below_full_speed_s']:.2f} s"]
    from ..core.safety.governor import BOUND_TOLERANCE
    b = m.get("bound")
    if b and "worst_margin_m_s" in b:
        held = b["held"]
        lines.append(f"  bound v_c ≤ {b['safety_factor']:g}·v_max (recomputed, within "
                     f"{b['pfl_distance_m']:g} m): worst margin {b['worst_margin_m_s']:+.4f} m/s at "
                     f"t={b['worst_margin_t_s']:.2f} s; settled {b.get('settled_worst_margin_m_s', math.nan):+.4f}"
                     f" m/s (max ratio {b.get('settled_max_ratio', math.nan):.4f}), max v_c/v_max "
                     f"{b.get('max_speed_ratio_near', math.nan):.4f}: "
                     f"{'held' if held else 'EXCEEDED'} (tolerance {100 * BOUND_TOLERANCE:g} %)")
    elif b:
        lines.append(f"  bound: no sample within pfl_distance {b['pfl_distance_m']:g} m")
    return lines


def sooner(percent: float) -> str:
    """'1.50 % sooner' / '0.01 % later' for a lap ``percent`` [%] sooner than the baseline."""
    if percent != percent:
        return "- (a lap not completed)"
    return f"{abs(percent):.2f} % {'sooner' if percent >= 0 else 'later'}"


def describe_lap_comparison(c: dict) -> list[str]:
    return [f"at the same ISO limit, {name} completes the lap {sooner(r['percent_sooner'])} "
            f"than {c['baseline']} ({r['lap_time_s']:.2f} vs {c['baseline_lap_time_s']:.2f} s, "
            f"ratio {r['lap_time_ratio']:.3f})" for name, r in c["runs"].items()]


# --------------------------------------------------------------------------- figures

def speed_scaling_figure(runs, path, safety_factor: float):
    """σ over time (runs overlaid) and, one panel per run with a person, v_c against
    safety_factor·v_max (``runs``: [(name, GovernorRecord)])."""
    from .figures import COLORS, _every, _save, plt
    with_person = [(n, r) for n, r in runs if r.crec is not None]
    fig, axes = plt.subplots(1 + len(with_person), 1, figsize=(10, 2.6 * (1 + len(with_person)) + 0.6),
                             sharex=True, squeeze=False)
    for k, (name, record) in enumerate(runs):
        step = _every(record.t.size)
        axes[0, 0].plot(record.t[step], record.speed_scaling[step], color=COLORS[k % len(COLORS)],
                        lw=1.0, label=name)
    axes[0, 0].set_ylabel("speed scaling σ"), axes[0, 0].set_ylim(-0.05, 1.05)
    axes[0, 0].grid(alpha=0.3), axes[0, 0].legend(fontsize=8)
    for ax, (name, record) in zip(axes[1:, 0], with_person):
        crec = record.crec
        step = _every(crec.t.size)
        ax.plot(crec.t[step], safety_factor * crec.column("permissible_speed")[step],
                color="tab:green", lw=1.2, label=f"{safety_factor:g}·v_max")
        ax.plot(crec.t[step], crec.column("approach_speed")[step], color="tab:blue", lw=1.0,
                label="v_c (recomputed)")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel("speed [m/s]"), ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3), ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Speed governor: σ and the approach speed against safety_factor·v_max "
                 "(estimates in simulation, not a certified safety function)", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def lap_time_figure(metrics: dict, comparison: dict, path):
    """Lap time per run (bars), the baseline's marked, with the % sooner."""
    from .figures import _save, plt
    names = [comparison["baseline"], *comparison["runs"]]
    laps = [comparison["baseline_lap_time_s"]] + [r["lap_time_s"] for r in comparison["runs"].values()]
    fig, ax = plt.subplots(figsize=(max(4, 1.6 * len(names)), 3.6))
    bars = ax.bar(names, laps, color=["tab:gray"] + ["tab:blue"] * (len(names) - 1))
    for bar, name in zip(bars[1:], comparison["runs"]):
        ax.annotate(f"{comparison['runs'][name]['percent_sooner']:+.1f} %",
                    (bar.get_x() + bar.get_width() / 2, bar.get_height()), ha="center",
                    va="bottom", fontsize=8)
    ax.set_ylabel("lap time [s]"), ax.set_ylim(0, max(laps) * 1.15)
    ax.set_title("Lap time at the same ISO/TS 15066 limit (speed governor)", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return _save(fig, path)

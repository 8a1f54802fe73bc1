"""The Markdown tables ``lwa4 validate-contact`` writes beside its results (``DIR/report.md``),
so that the documentation's figures come from a results file, not from hand:

- ``targets_table``: the issue's targets against this run's figures;
- ``duration_table``: where the plain ISO formula is non-conservative under the controller,
  by contact duration (simulated rows);
- ``gain_table``: the controller factor κ of the linearised model by region and gain scale;
- ``stress_table``: the stress cases against the unchanged prediction, expected directions.
Simulated, not measured collisions: not a certified safety function.
"""

from __future__ import annotations

import numpy as np

from ..core.safety.controlled_contact import controlled_force_factor

DURATION_BINS_S = (0.0, 0.01, 0.025, 0.05, 0.1, np.inf)
GAIN_SCALES = (0.5, 1.0, 2.0)
GAIN_TABLE_MASS = 2.0   # kg, m_R of the gain table (the LWA4D's wrist and flange)


def _nominal(rows, controller, oblique=None):
    return [r for r in rows if r["status"] == "ok" and r["case"] == "nominal"
            and r["controller"] == controller and (oblique is None or (r["oblique_deg"] > 0) == oblique)]


def targets_table(rows, cross_check: dict, wall_s: float, samples: int) -> str:
    """The targets of docs/contact-validation.md with this run's figures (rows of one or both
    controller settings; a target without rows in this run says so)."""
    lines = ["| case | target | this run |", "|---|---|---|"]
    lines.append(f"| M, m_R MuJoCo vs Pinocchio | ≤ 1e-9 relative | "
                 f"{cross_check['mass_matrix_relative']:.1e} / {cross_check['reflected_mass_relative']:.1e} |")

    def ratios(selected, key="ratio"):
        return np.array([r[key] for r in selected], dtype=float)

    head_on = ratios(_nominal(rows, "off", False))
    oblique = ratios(_nominal(rows, "off", True))
    controlled = ratios(_nominal(rows, "on"))
    iso_controlled = ratios(_nominal(rows, "on"), "ratio_iso")
    none = "(not in this run)"
    lines.append("| free arm, head-on, every region and link | \\|F_sim/F_pred − 1\\| ≤ 1 % (worst) | " +
                 (f"worst {100 * np.max(np.abs(head_on - 1)):.2f} % ({head_on.size} collisions; "
                  f"{100 * np.mean(np.abs(head_on - 1) <= 0.01):.0f} % within 1 %) |" if head_on.size else none + " |"))
    lines.append("| free arm, oblique 30° | ≤ 2 % at the 95th percentile | " +
                 (f"{100 * np.percentile(np.abs(oblique - 1), 95):.2f} % ({oblique.size} collisions) |"
                  if oblique.size else none + " |"))
    lines.append("| controller on, the monitor's prediction (κ with the motion terms) | \\|F_sim/F_pred,ctl − 1\\| "
                 "≤ 2 % (95th percentile), never below 0.98 | " +
                 (f"{100 * np.percentile(np.abs(controlled - 1), 95):.2f} %, lowest {controlled.min():.4f}, "
                  f"highest {controlled.max():.4f} "
                  f"({controlled.size} collisions; the ISO formula alone: up to {iso_controlled.max():.3f}) |"
                  if controlled.size else none + " |"))
    frozen = ratios(_nominal(rows, "on"), "ratio_frozen")
    frozen = frozen[np.isfinite(frozen)]
    if frozen.size:
        first_frozen = np.array([r["first_peak_force"] / r["predicted_force_frozen"] for r in _nominal(rows, "on")
                                 if r.get("predicted_force_frozen", 0.0) > 0.0
                                 and np.isfinite(r.get("first_peak_force", np.nan))])
        lines.append("| controller on, the frozen-posture κ alone (the monitor before the motion terms) | "
                     "(the same) | " f"{100 * np.percentile(np.abs(frozen - 1), 95):.2f} %, lowest "
                     f"{frozen.min():.4f}, highest {frozen.max():.4f}; the first (transient) peak: "
                     f"{first_frozen.min():.4f}–{first_frozen.max():.4f} |")
    nominal_on = _nominal(rows, "on")
    first = np.array([r["first_peak_force"] / r["predicted_force_controlled"] for r in nominal_on
                      if np.isfinite(r.get("first_peak_force", np.nan))])
    if first.size:
        pushed = sum(r["simulated_peak_force"] > 1.001 * r["first_peak_force"] for r in nominal_on)
        lines.append("| controller on, the monitor's prediction, the first (transient) peak | (the same) | "
                     f"{100 * np.percentile(np.abs(first - 1), 95):.2f} %, lowest {first.min():.4f}, "
                     f"highest {first.max():.4f} ({pushed} collision(s) pushed on to a later, higher peak) |")
    lines += _motion_lines(rows)
    governed = [r for r in rows if r["case"] == "governed" and r["status"] == "ok"]
    iso_only = [r for r in rows if r["case"] == "governed_iso_only" and r["status"] == "ok"]
    lines.append("| at the governor's v_max | simulated peak ≤ 1.02·F_T | " +
                 (", ".join(f"{r['region']} {r['simulated_peak_force'] / r['force_limit']:.4f}·F_T"
                            for r in governed) +
                  " (ISO-only governor: " + ", ".join(f"{r['simulated_peak_force'] / r['force_limit']:.4f}"
                                                     for r in iso_only) + ") |" if governed else none + " |"))
    lines.append(f"| `lwa4 validate-contact --samples {samples}` | ≤ 5 min wall | {wall_s:.0f} s "
                 "(on a shared, loaded machine) |")
    return "\n".join(lines)


def _motion_lines(rows) -> list[str]:
    """The same targets against the prediction with the arm's motion during the contact
    (``ratio_motion``, core/safety/contact_motion.py); nothing for rows without it."""
    def ratios(selected, key="ratio_motion"):
        values = np.array([r.get(key, np.nan) for r in selected], dtype=float)
        return values[np.isfinite(values)]

    lines = []
    head_on, oblique = ratios(_nominal(rows, "off", False)), ratios(_nominal(rows, "off", True))
    if head_on.size:
        lines.append("| free arm, head-on, with the motion during the contact | \\|F_sim/F_pred − 1\\| ≤ 1 % "
                     f"(worst) | worst {100 * np.max(np.abs(head_on - 1)):.2f} % ({head_on.size} collisions; "
                     f"{100 * np.mean(np.abs(head_on - 1) <= 0.01):.0f} % within 1 %) |")
    if oblique.size:
        lines.append("| free arm, oblique 30°, with the motion | ≤ 2 % at the 95th percentile | "
                     f"{100 * np.percentile(np.abs(oblique - 1), 95):.2f} % ({oblique.size} collisions) |")
    nominal_on = _nominal(rows, "on")
    controlled = ratios(nominal_on)
    if controlled.size:
        first = np.array([r["first_peak_force"] / r["predicted_force_motion"] for r in nominal_on
                          if r.get("predicted_force_motion", 0.0) > 0.0
                          and np.isfinite(r.get("first_peak_force", np.nan))])
        lines.append("| controller on, corrected, with the motion during the contact | \\|F_sim/F_pred,ctl − 1\\| ≤ 2 % "
                     f"(95th percentile), never below 0.98 | {100 * np.percentile(np.abs(controlled - 1), 95):.2f} %, "
                     f"lowest {controlled.min():.4f}, highest {controlled.max():.4f}; the first (transient) peak: "
                     f"{100 * np.percentile(np.abs(first - 1), 95):.2f} %, {first.min():.4f}–{first.max():.4f} |")
    return lines


def duration_table(rows) -> str:
    """F_sim / F_ISO, / F_κ (frozen posture), / F_ctl (the monitor's, κ with the motion terms)
    and / F_motion (the validated prediction with the motion) under the controller (nominal
    rows) by contact duration."""
    selected = _nominal(rows, "on")
    lines = ["| contact duration | collisions | F_sim/F_ISO median | max | F_sim/F_κ min "
             "| F_sim/F_ctl median | min | max | F_sim/F_motion median | min | max |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for lo, hi in zip(DURATION_BINS_S[:-1], DURATION_BINS_S[1:]):
        bin_rows = [r for r in selected if lo <= r["contact_duration"] < hi]
        label = f"{1e3 * lo:.0f}–{1e3 * hi:.0f} ms" if np.isfinite(hi) else f"≥ {1e3 * lo:.0f} ms"
        if not bin_rows:
            lines.append(f"| {label} | 0 |" + " – |" * 9)
            continue
        iso = np.array([r["ratio_iso"] for r in bin_rows])
        ctl = np.array([r["ratio"] for r in bin_rows])
        kappa = np.array([r.get("ratio_frozen", np.nan) for r in bin_rows], dtype=float)
        kappa = f"{np.nanmin(kappa):.4f}" if np.isfinite(kappa).any() else "–"
        motion = np.array([r.get("ratio_motion", np.nan) for r in bin_rows], dtype=float)
        motion = motion[np.isfinite(motion)]
        moved = (f"{np.median(motion):.4f} | {motion.min():.4f} | {motion.max():.4f}" if motion.size
                 else "– | – | –")
        lines.append(f"| {label} | {len(bin_rows)} | {np.median(iso):.4f} | {iso.max():.4f} | {kappa} | "
                     f"{np.median(ctl):.4f} | {ctl.min():.4f} | {ctl.max():.4f} | {moved} |")
    return "\n".join(lines)


def gain_table(body_model, kp: float, kv: float, kn: float) -> str:
    """κ = F_ctl/F_ISO for a contact at the tip (m_R = ``GAIN_TABLE_MASS``) per region, with the
    gains scaled by ``GAIN_SCALES``."""
    header = " | ".join(f"gains × {s:g}" for s in GAIN_SCALES)
    lines = [f"| region (m_R = {GAIN_TABLE_MASS:g} kg) | {header} |",
             "|---|" + "---|" * len(GAIN_SCALES)]
    for region in body_model.regions:
        values = [controlled_force_factor(1.0 / GAIN_TABLE_MASS, 0.0, region.mass, region.stiffness,
                                          s * kp, s * kv, s * kn) for s in GAIN_SCALES]
        lines.append(f"| {region.name} | " + " | ".join(f"{v:.4f}" for v in values) + " |")
    return "\n".join(lines)


def stress_table(rows) -> str:
    """F_sim / F_pred of each stress case (the prediction unchanged) with its expected direction."""
    from .stress import EXPECTED
    lines = ["| stress case | controller | collisions | median | min | max | expected |",
             "|---|---|---|---|---|---|---|"]
    for name, expected in EXPECTED.items():
        for controller in ("off", "on"):
            r = np.array([row["ratio"] for row in rows if row["case"] == name
                          and row["controller"] == controller and row["status"] == "ok"])
            if r.size:
                lines.append(f"| {name} | {controller} | {r.size} | {np.median(r):.4f} | {r.min():.4f} | "
                             f"{r.max():.4f} | {expected} |")
    return "\n".join(lines)


def report_text(rows, cross_check: dict, wall_s: float, samples: int, title: str) -> str:
    """The whole ``report.md``: the targets, and with controller rows the duration and gain
    tables."""
    from ..core.safety.body_model import load_body_model
    from .cases import controller_gains
    parts = [f"# {title}", "", "## Targets", "", targets_table(rows, cross_check, wall_s, samples), ""]
    if any(r["controller"] == "on" for r in rows):
        parts += ["## The ISO formula under the controller, by contact duration", "",
                  duration_table(rows), "", "## κ of the linearised model by gain scale", "",
                  gain_table(load_body_model(), *controller_gains()), ""]
    if any(r["case"] in ("sticking", "free_body", "armature", "joint_damping", "welded") for r in rows):
        parts += ["## Stress cases (reported, not tuned)", "", stress_table(rows), ""]
    parts.append("Simulated, not measured collisions: not a certified safety function.")
    return "\n".join(parts) + "\n"


def read_results(directory):
    """(rows, summary) of a ``lwa4 validate-contact`` output directory."""
    import json
    from pathlib import Path
    import pyarrow.parquet as pq
    directory = Path(directory)
    rows = pq.read_table(str(directory / "results.parquet")).to_pylist()
    return rows, json.loads((directory / "summary.json").read_text())


def main(argv=None) -> int:
    """``python -m lwa4_posture_control.validation.report DIR [DIR …]``: one report of the
    rows of every directory (e.g. a --controller off and a --controller on run) on stdout."""
    import argparse
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("directories", nargs="+")
    args = parser.parse_args(argv)
    rows, walls, samples, check = [], [], [], None
    for directory in args.directories:
        more, summary = read_results(directory)
        rows += more
        walls.append(summary["wall_s"])
        samples.append(summary["samples"])
        check = summary["cross_check"] if check is None else {
            key: max(check[key], value) for key, value in summary["cross_check"].items()}
    title = "lwa4 validate-contact: " + ", ".join(args.directories)
    print(report_text(rows, check, max(walls), max(samples), title), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python3
"""The speed governor's scenario (deterministic: simulated time only; asserts nothing).

Runs the documented command (docs/speed-governor.md): the wide 10 s lap of
``config/pfl_scenario.yaml`` past a face standing at (−0.45, −0.35, 0.73) m, the objectives at
the contact point, the governor ``iso_ts_15066``, for ``none``, ``minimize_force`` and
``minimize_effective_mass`` and ``maximize_force`` (the clamping force of ``minimize_force``
against ``none`` and ``maximize_force`` at the same path time, docs/clamping.md); and ``none``
once more with the governor off (the exceedance the
governor prevents). Writes ``benchmarks/results/governor_scenario.json``. Estimates in
simulation, not a certified safety function.

    python benchmarks/governor_scenario.py
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import ROOT, Results  # noqa: E402

SCENARIO = ["--params", str(ROOT / "config" / "pfl_scenario.yaml"), "--human", "-0.45", "-0.35", "0.73",
            "--body-region", "face", "--path-duration", "10", "--duration", "14",
            "--objective-point", "contact"]
OBJECTIVES = ("none", "minimize_force", "minimize_effective_mass", "maximize_force")


def _run(lwa4, out: Path, governor: str, objectives) -> dict:
    code = lwa4(["experiment", "--out", str(out), *SCENARIO, "--governor", governor,
                 "--objective", *objectives])
    if code != 0:
        raise SystemExit(f"governor_scenario: lwa4 experiment exited {code}")
    return json.loads((out / "metrics.json").read_text())


def _add_run(results: Results, key: str, label: str, m: dict) -> None:
    results.add(f"{key}.lap_time_s", m["lap_time_s"], "s", label=f"lap time, {label}", digits=4)
    results.add(f"{key}.min_speed_scaling", m["min_speed_scaling"], "", label=f"min σ, {label}")
    results.add(f"{key}.max_speed_ratio", m["max_speed_ratio"], "", label=f"max v_c/v_max, {label}")
    results.add(f"{key}.max_predicted_force_N", m["max_predicted_force_N"], "N",
                label=f"max predicted force (F_T {m['force_limit_N']:.0f} N), {label}")
    if "bound_worst_margin_settled_m_s" in m:
        results.add(f"{key}.bound_worst_margin_settled_m_s", m["bound_worst_margin_settled_m_s"], "m/s",
                    label=f"worst margin of v_c ≤ safety_factor·v_max, settled samples, {label}")
        results.add(f"{key}.bound_max_ratio_settled", m["bound_max_ratio_settled"], "",
                    label=f"max v_c/(safety_factor·v_max), settled samples, {label}",
                    target="<= 1.01", digits=4)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    from lwa4_posture_control.app.cli import main as lwa4

    results = Results("governor_scenario", deterministic=True)
    with tempfile.TemporaryDirectory(prefix="governor_scenario-") as tmp:
        off = _run(lwa4, Path(tmp) / "off", "off", ["none"])
        on = _run(lwa4, Path(tmp) / "on", "iso_ts_15066", OBJECTIVES)
    _add_run(results, "off_none", "governor off, none", off["none"])
    for objective in OBJECTIVES:
        _add_run(results, objective, f"governed, {objective}", on[objective])
    for objective, c in on["lap_comparison"].items():
        if isinstance(c, dict):
            results.add(f"{objective}.percent_sooner", c["percent_sooner"], "%",
                        label=f"governed lap of {objective}, % sooner than none")
    for other, c in on["clamping_comparison"]["against"].items():
        results.add(f"clamping.minimize_force_vs_{other}.fraction_of_time_lower",
                    100.0 * c["fraction_of_time_lower"], "%",
                    label=f"F_clamp of minimize_force lower than {other}'s, share of the path")
        results.add(f"clamping.minimize_force_vs_{other}.median_change_percent",
                    c["median_change_percent"], "%",
                    label=f"F_clamp of minimize_force against {other}, median change")
    results.add("clamping.max_clamping_force_near_N", on["minimize_force"]["max_clamping_force_near_N"],
                "N", label="max F_clamp within pfl_distance, governed, minimize_force "
                           f"(F_s {on['minimize_force']['clamping_force_limit_N']:.0f} N)")
    results.write()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The paper experiment's figures (deterministic: simulated time only; asserts nothing).

Runs the two documented commands, ``lwa4 experiment --out DIR`` (1 kHz, full compensation)
and ``lwa4 experiment --out DIR --preset paper`` (100 Hz, N_c = g), each for
``minimize_force`` and ``maximize_force``, and writes their metrics to
``benchmarks/results/paper_experiment.json`` with the paper's bounds as targets: tip error
≤ 0.7 mm and sub-task error ≤ 0.015 rad/s (its 100 Hz setting), ≤ 0.01 mm at 1 kHz.

    python benchmarks/paper_experiment.py
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402

#: preset -> (lwa4 experiment options, target of the max tip error [mm])
PRESETS = {"default": ([], "<= 0.01"), "paper": (["--preset", "paper"], "<= 0.7")}
OBJECTIVES = ("minimize_force", "maximize_force")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    from lwa4_posture_control.app.cli import main as lwa4

    results = Results("paper_experiment", deterministic=True)
    with tempfile.TemporaryDirectory(prefix="paper_experiment-") as tmp:
        for preset, (options, tip_target) in PRESETS.items():
            out = Path(tmp) / preset
            code = lwa4(["experiment", "--out", str(out), *options])
            if code != 0:
                raise SystemExit(f"paper_experiment: lwa4 experiment {' '.join(options)} exited {code}")
            metrics = json.loads((out / "metrics.json").read_text())
            for objective in OBJECTIVES:
                m, key = metrics[objective], f"{preset}.{objective}"
                results.add(f"{key}.max_tip_error_mm", 1e3 * m["max_tip_error_m"], "mm",
                            label=f"max tip error, {preset}, {objective}", target=tip_target)
                results.add(f"{key}.rms_tip_error_mm", 1e3 * m["rms_tip_error_m"], "mm",
                            label=f"RMS tip error, {preset}, {objective}")
                results.add(f"{key}.max_subtask_error_after_2s", m["max_subtask_error_after_2s"], "rad/s",
                            label=f"max ‖ė_N‖ after 2 s, {preset}, {objective}", target="<= 0.015")
                results.add(f"{key}.force_measure_end", m["force_measure_end"], "m²",
                            label=f"uᵀJJᵀu at the end, {preset}, {objective}", digits=4)
                results.add(f"{key}.phi_end", m["phi_end"], "1/m",
                            label=f"φ at the end, {preset}, {objective}", digits=4)
                results.add(f"{key}.max_speed_fraction", m["max_speed_fraction"], "",
                            label=f"max joint speed / URDF limit, {preset}, {objective}", target="<= 1")
            comparison = metrics["comparison"]
            results.add(f"{preset}.min_ratio_after_5s", comparison["min_ratio_after"], "",
                        label=f"uᵀJJᵀu minimise/maximise, smallest ratio after 5 s, {preset}",
                        target="> 1", digits=4)
            results.add(f"{preset}.end_ratio", comparison["end_ratio"], "",
                        label=f"uᵀJJᵀu minimise/maximise at the end, {preset}", target="> 1", digits=4)
    results.write()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The per-arm table of docs/robots.md (deterministic: simulated time only; asserts nothing).

For every packaged arm (``config/robots/``: lwa4d, panda, ur5) it runs the two documented
commands of docs/robots.md "Results per arm":

- the paper experiment, ``lwa4 experiment --robot NAME`` (default preset, 1 kHz, 20 s,
  minimize_force and maximize_force): the tip error after 2 s and uᵀJJᵀu of the minimising
  run over the maximising run's (smallest after 5 s, and at the end);
- the governed lap past a face placed for that arm (``FACES``), ``lwa4 experiment --robot NAME
  --params config/pfl_scenario.yaml --human X Y Z --body-region face --governor iso_ts_15066
  --path-duration 10 --duration 14 --objective none minimize_force --objective-point contact``:
  the lap time, v_c/v_max within pfl_distance and the smallest distance of each objective;

and writes ``benchmarks/results/robots.json``. The cycle time against each arm's Pinocchio
floor is bench_core's (``python benchmarks/bench_core.py --robot NAME``,
``bench_core[_NAME].json``); the table takes it from there. Estimates in simulation, not a
certified safety function.

    python benchmarks/robots.py [--robots lwa4d panda ur5]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import ROOT, Results  # noqa: E402

ARMS = ("lwa4d", "panda", "ur5")
#: the face of each arm's governed lap [m, its base frame]: beside the wide lap of
#: config/pfl_scenario.yaml around that arm's rest tip
FACES = {"lwa4d": (-0.45, -0.35, 0.73), "panda": (0.45, -0.4, 0.5), "ur5": (0.75, -0.25, 0.3)}
GOVERNED = ["--params", str(ROOT / "config" / "pfl_scenario.yaml"), "--body-region", "face",
            "--governor", "iso_ts_15066", "--path-duration", "10", "--duration", "14",
            "--objective", "none", "minimize_force", "--objective-point", "contact"]


def _experiment(lwa4, out: Path, options) -> dict:
    code = lwa4(["experiment", "--out", str(out), *options])
    if code != 0:
        raise SystemExit(f"robots: lwa4 experiment {' '.join(options)} exited {code}")
    return json.loads((out / "metrics.json").read_text())


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", nargs="+", default=list(ARMS), choices=ARMS)
    args = parser.parse_args(argv)
    from lwa4_posture_control.app.cli import main as lwa4

    results = Results("robots", deterministic=True)
    with tempfile.TemporaryDirectory(prefix="robots-") as tmp:
        for arm in args.robots:
            paper = _experiment(lwa4, Path(tmp) / arm / "paper", ["--robot", arm])
            for objective in ("minimize_force", "maximize_force"):
                results.add(f"{arm}.{objective}.max_tip_error_after_2s_mm",
                            1e3 * paper[objective]["max_tip_error_after_2s_m"], "mm",
                            label=f"{arm}: max tip error after 2 s, paper experiment, {objective}",
                            target="<= 0.01")
                results.add(f"{arm}.{objective}.max_speed_fraction", paper[objective]["max_speed_fraction"],
                            "", label=f"{arm}: max joint speed / limit, paper experiment, {objective}",
                            target="<= 1")
            comparison = paper["comparison"]
            results.add(f"{arm}.min_ratio_after_5s", comparison["min_ratio_after"], "",
                        label=f"{arm}: uᵀJJᵀu minimise/maximise, smallest ratio after 5 s",
                        target="> 1", digits=4)
            results.add(f"{arm}.end_ratio", comparison["end_ratio"], "",
                        label=f"{arm}: uᵀJJᵀu minimise/maximise at the end", target="> 1", digits=4)
            face = FACES[arm]
            results.add(f"{arm}.face", " ".join(f"{c:g}" for c in face), "m",
                        label=f"{arm}: the face of the governed lap [m]")
            governed = _experiment(lwa4, Path(tmp) / arm / "governed",
                                   ["--robot", arm, "--human", *map(str, face), *GOVERNED])
            for objective in ("none", "minimize_force"):
                m = governed[objective]
                results.add(f"{arm}.{objective}.lap_time_s", m["lap_time_s"], "s",
                            label=f"{arm}: governed lap past the face, {objective}", digits=4)
                results.add(f"{arm}.{objective}.max_speed_ratio_near", m["max_speed_ratio_near"], "",
                            label=f"{arm}: max v_c/v_max within pfl_distance, governed, {objective}",
                            target="<= 1")
                results.add(f"{arm}.{objective}.min_distance_m", m["min_distance_m"], "m",
                            label=f"{arm}: smallest distance arm-face, governed, {objective}")
    results.write()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""What a continuous self-motion can reach of the oracle's gain (docs/posture-suite.md, "What
the self-motion can reach"); deterministic. Not a certified safety function.

The oracle (pfl_bench/oracle.py) takes at every path time τ_k the best posture anywhere on the
self-motion manifold; on the LWA4D those lie 1.5–4 rad (joint-space norm) from the posture that
objective ``none`` has there, on other IK branches, and differ from one τ_k to the next by as
much. A self-motion moves the posture continuously and, within the joint speed limits, by a few
tenths of a radian within a binding stretch. So for each scenario of the LWA4D suite this
takes, at the oracle's K path times, the best σ*(q) over the manifold within a joint-space ball
of radius r around ``none``'s governed posture at τ_k (IK from ``SEEDS`` seeds q_none + N(0,
r²/n) per joint, kept when ‖q − q_none‖ ≤ r and touching no body point), and the lap time
Σ(T/K)/σ (the oracle's rule). Reported as % shorter than the same rule on ``none``'s own
postures, and the same rule on ``maximize_pfl_speed``'s governed postures: what it reached of
σ* along the path.

Usage: python benchmarks/posture_reach.py [--seeds N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402

RADII = (0.1, 0.25, 0.5, 1.0)   # rad, joint-space norm
SEEDS = 40                      # IK seeds per path time and radius


def governed_postures(scenario, model, objective):
    """(τ [s], q [rad]) of every cycle of the governed run (pfl_bench/run.py's loop)."""
    from lwa4_posture_control.core.control.session import ControlSession
    from lwa4_posture_control.core.robot.simulator import ArmSimulator
    from lwa4_posture_control.pfl_bench.run import RATE

    session = ControlSession(model, scenario.controller_config(objective, True))
    sim = ArmSimulator(model, scenario.q0, dt=1.0 / RATE)
    taus, postures, tau = [], [], 0.0
    for k in range(int(round(scenario.duration * RATE))):
        step = session.step(sim.q, sim.qd, k / RATE, body_points=scenario.person_at(tau))
        tau = step.path_time
        taus.append(tau)
        postures.append(sim.q.copy())
        sim.step(step.output.tau, 1.0 / RATE)
    return np.array(taus), np.array(postures)


def reach(scenario, seeds: int = SEEDS) -> dict:
    """{"none": T, "maximize_pfl_speed": T, r: T} [s] by the oracle's rule (module docstring)."""
    from lwa4_posture_control.pfl_bench.oracle import Oracle, lap_time, path_times

    model = scenario.model()
    oracle = Oracle(scenario, model)
    taus = path_times(oracle.lap)
    runs = {objective: governed_postures(scenario, model, objective)
            for objective in ("none", "maximize_pfl_speed")}
    rng = np.random.default_rng(0)
    sigma = {key: [] for key in (*runs, *RADII)}
    for tau in taus:
        for objective, (run_taus, postures) in runs.items():
            sigma[objective].append(oracle.sigma(postures[np.argmin(abs(run_taus - tau))], tau)[0])
        run_taus, postures = runs["none"]
        q_none = postures[np.argmin(abs(run_taus - tau))]
        start = sigma["none"][-1]
        target = oracle.trajectory.sample(tau)[0]
        for radius in RADII:
            best = start
            if start < 1.0:
                spread = radius / np.sqrt(q_none.size)
                for q in oracle.ik.self_motion_samples(
                        target, [q_none + rng.normal(scale=spread, size=q_none.size) for _ in range(seeds)]):
                    if np.linalg.norm(q - q_none) <= radius:
                        value, closest = oracle.sigma(q, tau)
                        if closest > 0.0:
                            best = max(best, value)
            sigma[radius].append(best)
    return {key: lap_time(values, oracle.lap) for key, values in sigma.items()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=SEEDS, help=f"IK seeds per path time and radius (default {SEEDS})")
    args = parser.parse_args(argv)
    from lwa4_posture_control.pfl_bench.scenario import load_suite

    results = Results("posture_reach", deterministic=True)
    for scenario in load_suite():
        laps = reach(scenario, args.seeds)
        base = laps["none"]
        results.add(f"{scenario.name}.T_none_s", base, "s", digits=4,
                    label=f"{scenario.name}: Σ(T/K)/σ*(q) on none's governed postures")
        line = [f"{scenario.name}: none {base:.3f} s"]
        for key in (*RADII, "maximize_pfl_speed"):
            gain = 100.0 * (base - laps[key]) / base
            name = f"within_{key}_rad" if key in RADII else key
            label = (f"best posture within {key} rad of none's" if key in RADII
                     else "maximize_pfl_speed's governed postures")
            results.add(f"{scenario.name}.{name}.percent_shorter", gain, "%", digits=2,
                        label=f"{scenario.name}: {label}, % shorter")
            line.append(f"{name} {gain:+.2f} %")
        print(", ".join(line), flush=True)
    results.write()


if __name__ == "__main__":
    main()

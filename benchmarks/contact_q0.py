#!/usr/bin/env python3
"""Contact-safety figures of the core (prints, asserts nothing).

1. At the demo/paper rest posture q0, for a few person positions: the closest link, the
   posture-dependent reflected mass m_R at the contact point, and v_max of three body regions
   with that m_R against ISO/TS 15066's simplification m_R = (moving mass)/2 + payload
   (no payload here). Deterministic: no timing.
2. ``ControlSession.step`` per cycle, median and p99 [µs], without a person (the baseline,
   measured in the same run), with 1 and with 15 body points, objective at the tip and at the
   contact point. The person's points are fixed (one input, as a standing person), so the
   spheres are placed once and each cycle is one ``pin.computeDistances`` over all pairs.

Usage: python benchmarks/contact_q0.py [--cycles N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from lwa4_posture_control.core.safety.body_model import load_body_model, permissible_speed
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.offline.warmup import warm_up

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402

REGIONS = ("face", "chest", "hands_fingers")


def posture_table(model: ArmModel, results) -> None:
    body = load_body_model()
    monitor = ContactMonitor(model, body)
    q0 = np.array(PAPER_Q0)
    state = model.state(q0, np.zeros(model.n))
    joints = model.joint_placements(q0)
    moving_mass = sum(inertia.mass for inertia in model.model.inertias[1:])
    standard = moving_mass / 2.0
    print(f"q0 = {np.rad2deg(q0).round(1).tolist()} deg; moving mass (estimated) {moving_mass:.2f} kg, "
          f"ISO/TS 15066 simplification m_R = {standard:.2f} kg")
    print(f"{'person (0.05 m sphere)':34s} {'link':11s} {'d [m]':>6s} {'m_R [kg]':>8s}  "
          + "  ".join(f"v_max {r} [m/s] (std)" for r in REGIONS))
    places = (("beyond_tip", "0.3 m beyond the tip along +x", joints[-1] + [0.3, 0.0, 0.0]),
              ("above_tip", "0.3 m above the tip", joints[-1] + [0.0, 0.0, 0.3]),
              ("beside_elbow", "0.3 m beside the elbow (+y)", joints[3] + [0.0, 0.3, 0.0]),
              ("beside_wrist", "0.3 m beside the wrist (+y)", joints[5] + [0.0, 0.3, 0.0]),
              ("demo_near_point", "demo walk's near point (0,-0.5,0.6)", np.array([0.0, -0.5, 0.6])))
    for key, label, centre in places:
        c = monitor.evaluate(state, BodyPoints.single(centre, 0.05, "face"))
        speeds = "  ".join(f"{permissible_speed(body.region(r), c.reflected_mass):10.3f} "
                           f"({permissible_speed(body.region(r), standard):.3f})" for r in REGIONS)
        print(f"{label:34s} {c.link_name:11s} {c.distance:6.3f} {c.reflected_mass:8.2f}  {speeds}")
        results.add(f"{key}.link", c.link_name, label=f"closest link, person {label}", deterministic=True)
        results.add(f"{key}.distance_m", c.distance, "m", label=f"distance, person {label}", deterministic=True)
        results.add(f"{key}.reflected_mass_kg", c.reflected_mass, "kg", label=f"m_R, person {label}",
                    deterministic=True)
        for region in REGIONS:
            results.add(f"{key}.v_max_{region}", permissible_speed(body.region(region), c.reflected_mass),
                        "m/s", label=f"v_max {region}, person {label}", deterministic=True)
    results.add("iso.reflected_mass_kg", standard, "kg",
                label="ISO/TS 15066 simplification: half the moving mass (estimated)", deterministic=True)
    for region in REGIONS:
        results.add(f"iso.v_max_{region}", permissible_speed(body.region(region), standard), "m/s",
                    label=f"v_max {region} with the ISO simplification", deterministic=True)


def _cycle_times(model, config, points, cycles):
    session = ControlSession(model, config)
    rng = np.random.default_rng(0)
    q0 = np.array(PAPER_Q0)
    states = [(q0 + rng.normal(scale=0.02, size=model.n), rng.normal(scale=0.05, size=model.n))
              for _ in range(64)]
    out = np.empty(cycles)
    for k in range(cycles):
        q, qd = states[k % len(states)]
        t0 = time.perf_counter_ns()
        session.step(q, qd, k * 1e-3, body_points=points)
        out[k] = time.perf_counter_ns() - t0
    return out[cycles // 10:] / 1e3


#: case label -> results key of its figures
CASE_KEYS = {"no person (baseline)": "no_person"}


def cycle_costs(model: ArmModel, cycles: int, results) -> None:
    rng = np.random.default_rng(1)
    one = np.array([[0.0, -0.5, 0.6]])
    fifteen = np.vstack([one, rng.uniform([-0.8, -0.8, 0.0], [0.8, 0.8, 1.6], size=(14, 3))])
    cases = [("no person (baseline)", "tip", None)]
    for point in ("tip", "contact"):
        for label, rows in (("1 body point", one), ("15 body points", fifteen)):
            cases.append((f"{label}, objective at the {point}", point, rows))
    baseline = None
    print(f"\nControlSession.step, {cycles} cycles each (first 10 % dropped), µs:")
    for label, point, rows in cases:
        params = {"objective_point": point}
        if rows is not None:
            params.update(body_point_regions=["hands_fingers"] * len(rows),
                          body_point_radii=[0.05] * len(rows))
        config = ControllerConfig.from_parameters(params)
        points = None if rows is None else BodyPoints(rows, [0.05] * len(rows), ["hands_fingers"] * len(rows))
        t = _cycle_times(model, config, points, cycles)
        median = float(np.median(t))
        baseline = baseline or median
        print(f"  {label:42s} median {median:7.1f}  p99 {np.percentile(t, 99):7.1f}  "
              f"({median / baseline:.2f} × baseline)")
        key = CASE_KEYS.get(label) or (f"{len(rows)}_body_point{'s' if len(rows) > 1 else ''}_{point}")
        target = None if rows is None else ("<= 60" if len(rows) == 1 else "<= 150")
        results.add(f"step_{key}_median_us", median, "µs", label=f"ControlSession.step, {label}, median",
                    target=target)
        results.add(f"step_{key}_p99_us", np.percentile(t, 99), "µs", label=f"ControlSession.step, {label}, p99")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=20000)
    args = parser.parse_args()
    results = Results("contact_q0")
    warm_up()
    model = ArmModel()
    posture_table(model, results)
    cycle_costs(model, args.cycles, results)
    results.write()


if __name__ == "__main__":
    main()

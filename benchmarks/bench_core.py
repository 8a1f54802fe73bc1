#!/usr/bin/env python3
"""Core benchmark (prints figures, asserts nothing).

1. Controller cycle time (median, p99) of ``PostureController.compute`` and, in the same run,
   the bare Pinocchio calls one cycle makes (the floor), with their ratio. The kernels are
   compiled (or loaded from numba's cache) before timing starts.
2. Offline experiment speed: simulated seconds per wall second at 1 kHz (full 20 s run), and
   the share of it spent in the simulator.

Usage: python benchmarks/bench_core.py [--cycles N] [--duration S]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from lwa4_posture_control.core.controller import PostureController
from lwa4_posture_control.core.experiment import PAPER_Q0, preset, run_experiment
from lwa4_posture_control.core.model import ArmModel
from lwa4_posture_control.core.simulator import ArmSimulator
from lwa4_posture_control.core.warmup import warm_up


def _timings(fn, args_list):
    out = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter_ns()
        fn(*args)
        out[i] = time.perf_counter_ns() - t0
    return out / 1e3  # µs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=20000)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()

    warm_up()
    model = ArmModel()
    controller = PostureController(model, "minimize_force")
    rng = np.random.default_rng(0)
    q0 = np.array(PAPER_Q0)
    states = [(q0 + rng.normal(scale=0.05, size=7), rng.normal(scale=0.1, size=7)) for _ in range(args.cycles)]
    x_d = model.tip_position(q0)
    zero3, u = np.zeros(3), np.array([1.0, 0.0, 0.0])
    m, d, fid = model.model, model.model.createData(), model.tip_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def floor(q, qd):
        # exactly the calls ArmModel.state makes; g(q) alone is computed only for the
        # ``paper`` compensation, not in this ``full`` cycle
        pin.computeJointJacobiansTimeVariation(m, d, q, qd)
        pin.updateFramePlacement(m, d, fid)
        pin.getFrameJacobian(m, d, fid, lwa)
        pin.getFrameJacobianTimeVariation(m, d, fid, lwa)
        pin.crba(m, d, q)
        pin.computeMinverse(m, d, q)
        pin.nonLinearEffects(m, d, q, qd)

    def cycle(q, qd):
        controller.compute(q, qd, x_d, zero3, zero3, u, zero3)

    # interleave in blocks so both see the same machine load
    floor_t, cycle_t = [], []
    for start in range(0, args.cycles, 1000):
        block = states[start:start + 1000]
        floor_t.append(_timings(floor, block))
        cycle_t.append(_timings(cycle, block))
    floor_t, cycle_t = np.concatenate(floor_t), np.concatenate(cycle_t)
    print(f"controller cycle over {args.cycles} states")
    print(f"  PostureController.compute   median {np.median(cycle_t):7.1f} µs   p99 {np.percentile(cycle_t, 99):7.1f} µs")
    print(f"  bare Pinocchio calls (floor) median {np.median(floor_t):7.1f} µs   p99 {np.percentile(floor_t, 99):7.1f} µs")
    print(f"  ratio (median)               {np.median(cycle_t) / np.median(floor_t):7.1f} ×   (target ≤ 4×, median ≤ 100 µs)")

    sim = ArmSimulator(model, q0)
    tau = model.gravity_torque(q0)
    sim_t = _timings(lambda: sim.step(tau), [()] * 2000)
    cfg = preset("default", duration=args.duration)
    t0 = time.perf_counter()
    run_experiment(cfg, model)
    wall = time.perf_counter() - t0
    print(f"offline experiment, 1 kHz, {args.duration:g} s simulated")
    print(f"  wall {wall:.2f} s  ->  {args.duration / wall:.1f} × real time   (target ≥ 20×)")
    print(f"  simulator step (RK4, 4 ABA calls) median {np.median(sim_t):.1f} µs per 1 ms step")


if __name__ == "__main__":
    main()

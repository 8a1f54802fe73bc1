#!/usr/bin/env python3
"""posture_controller callback benchmark (prints figures, asserts nothing).

Runs the node in this process (isolated DDS domain, localhost only) and calls its joint-state
callback directly on prepared JointState messages, serialized as the raw subscription
delivers them: the full cycle (reading the message, name match, core call, the command and
the diagnostics filled and published, the auxiliary topics every 10th cycle). Baseline in the same run: the bare
core call (``ArmModel.state`` + ``compute_from_state``) on the same states, in blocks of 100
cycles alternating with the callback's. Prints the median
and p99 of both and their ratio; ``--profile`` adds a cProfile listing of the callback.

``--gap-us G`` sleeps G µs between calls (both loops), as a real process waits for the next
state: a tight loop keeps caches and the CPU warm and under-states the real per-cycle cost
(here ~3x: a callback of ~170 µs back to back takes ~500 µs of CPU after a 0.5 ms idle gap).

Usage: python benchmarks/bench_posture_controller.py [--cycles N] [--gap-us G] [--profile]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402

BLOCK = 100   # cycles per block; the core loop and the callback loop alternate by block

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--gap-us", type=float, default=0.0,
                        help="idle time between calls [µs] (default 0: back to back)")
    args = parser.parse_args()
    results = Results("bench_posture_controller")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from lwa4_posture_control.core.offline.experiment import PAPER_Q0
    from lwa4_posture_control.nodes.stamps import nanoseconds_to_stamp
    from lwa4_posture_control.nodes.posture_controller import PostureControllerNode

    rclpy.init(args=["bench"], domain_id=1 + (os.getpid() + 50) % 101)
    node = PostureControllerNode()
    rng = np.random.default_rng(0)
    messages = []
    for k in range(args.cycles):
        msg = JointState()
        msg.header.stamp = nanoseconds_to_stamp(k * 1_000_000)
        msg.name = list(node.joints)
        msg.position = (np.array(PAPER_Q0) + rng.normal(0, 0.01, 7)).tolist()
        msg.velocity = rng.normal(0, 0.05, 7).tolist()
        messages.append(msg)
    # baseline: the core alone on the same states
    model, controller, trajectory = node.model, node.controller, node.config.make_trajectory(
        node.model.tip_position(np.array(PAPER_Q0)))
    u, u_rate = np.array([1.0, 0.0, 0.0]), np.zeros(3)
    gap = args.gap_us * 1e-6

    def pause():
        if gap:
            time.sleep(gap)

    core = np.empty(args.cycles)
    full = np.empty(args.cycles)
    payloads = [serialize_message(msg) for msg in messages]
    profiler = None
    if args.profile:
        import cProfile
        import pstats
        profiler = cProfile.Profile()
    # The two loops alternate in blocks of BLOCK cycles, so that a drift of the shared machine
    # during the run affects both alike (one loop after the other gave 2.6x and 3.3x in
    # consecutive runs).
    for start in range(0, args.cycles, BLOCK):
        block = range(start, min(start + BLOCK, args.cycles))
        for k in block:
            msg = messages[k]
            pause()
            t0 = time.perf_counter()
            state = model.state(np.asarray(msg.position), np.asarray(msg.velocity))
            controller.compute_from_state(state, *trajectory.sample(k * 1e-3), u, u_rate)
            core[k] = time.perf_counter() - t0
        if profiler is not None:
            profiler.enable()
        for k in block:
            pause()
            t0 = time.perf_counter()
            node._on_joint_state(payloads[k])
            full[k] = time.perf_counter() - t0
        if profiler is not None:
            profiler.disable()
    if profiler is not None:
        pstats.Stats(profiler).sort_stats("tottime").print_stats(25)
    cpu_us = node.timing_summary()["cpu_median_us"]
    node.destroy_node()
    rclpy.shutdown()
    for name, samples in (("core call (baseline)", core), ("node callback", full)):
        us = samples * 1e6
        print(f"{name:22s} median {np.median(us):7.1f} us   p99 {np.percentile(us, 99):7.1f} us")
    print(f"callback / core: median {np.median(full) / np.median(core):.2f}x, "
          f"p99 {np.percentile(full, 99) / np.percentile(core, 99):.2f}x over {args.cycles} cycles"
          f"{f', {args.gap_us:g} us apart' if gap else ', back to back'}")
    print(f"node callback thread CPU time median {cpu_us:7.1f} us")
    spacing = f"{args.gap_us:g} µs apart" if gap else "back to back"
    results.add("core_median_us", np.median(core) * 1e6, "µs", label=f"core call (baseline), median, {spacing}")
    results.add("callback_median_us", np.median(full) * 1e6, "µs", label=f"node callback, median, {spacing}")
    results.add("callback_ratio", np.median(full) / np.median(core), "×",
                label=f"node callback / core call, medians, {spacing}", target="<= 3")
    results.add("callback_cpu_median_us", cpu_us, "µs", label="node callback thread CPU time, median")
    results.write()


if __name__ == "__main__":
    main()

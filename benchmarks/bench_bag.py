"""Bag benchmark (prints figures, no assertions; the machine is shared and noisy).

1. Analysis speed: messages per second of ``analysis.bag.load_run`` + ``metrics.run_metrics``
   on a bag of an offline run, against a bare ``rosbags`` read of the same bag (iterate and
   deserialize every message) and a raw read (no deserialization), measured in the same run.
2. Recorder CPU at 1 kHz: the recorder process's utime+stime (/proc/<pid>/stat) over a burst
   of N messages at 1 kHz on each of K topics from an in-process publisher, against its idle
   CPU over the same wall time.

    .venv/bin/python benchmarks/bench_bag.py [--duration 10] [--topics 4] [--burst 5]
        [--older-layout]

The bag has today's controller layout (auxiliary topics at 100 Hz, their values in the
diagnostics) unless ``--older-layout``.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "benchmarks"))
from results import Results  # noqa: E402


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_analysis(duration: float, tmp: Path, figures: Results, older_layout: bool = False) -> None:
    from rosbags.rosbag2 import Reader
    from lwa4_posture_control.analysis.bag import load_run, typestore
    from lwa4_posture_control.analysis.log_bag import write_log_bag
    from lwa4_posture_control.analysis.metrics import run_metrics
    from lwa4_posture_control.core.offline.experiment import preset, run_experiment
    from lwa4_posture_control.core.robot.model import ArmModel
    model = ArmModel()
    log = run_experiment(preset("default", duration=duration), model)
    bag = tmp / "bag"
    # today's controller layout (the auxiliary topics thinned to 100 Hz, layout.py); the older
    # layout, every topic every cycle, with --older-layout
    counts = write_log_bag(log, bag, human_position=(-0.2, 0.3, 0.6),
                           auxiliary_rate=None if older_layout else 100.0)
    total = sum(counts.values())
    store = typestore()

    def raw():
        with Reader(bag) as reader:
            return sum(1 for _ in reader.messages())

    def bare():
        with Reader(bag) as reader:
            return sum(1 for conn, _, data in reader.messages()
                       if store.deserialize_cdr(data, conn.msgtype) is not None)

    def analysis():
        run_metrics(load_run(bag, model.joint_names), model)
        return total

    print(f"analysis of a {duration:g} s offline run at 1 kHz: {total} messages, "
          f"{sum(p.stat().st_size for p in bag.iterdir()) / 1e6:.1f} MB")
    results = {}
    for name, fn in (("rosbags raw read (no deserialization)", raw),
                     ("rosbags read + deserialize_cdr (baseline)", bare),
                     ("load_run + run_metrics (analysis)", analysis)):
        best = float("inf")
        for _ in range(2):
            start = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - start)
        results[name] = best
        print(f"  {name:44s} {best:7.2f} s  {total / best:9.0f} msg/s")
    base = results["rosbags read + deserialize_cdr (baseline)"]
    print(f"  analysis / baseline time ratio: {results['load_run + run_metrics (analysis)'] / base:.2f}")
    layout = "older layout" if older_layout else "auxiliary topics at 100 Hz"
    figures.add("analysis_msg_per_s", total / results["load_run + run_metrics (analysis)"], "msg/s",
                label=f"lwa4 analyze loading + metrics of a {duration:g} s bag ({total} messages, {layout})")
    figures.add("baseline_msg_per_s", total / base, "msg/s", label="bare rosbags read + deserialize (baseline)")
    figures.add("analysis_baseline_time_ratio", results["load_run + run_metrics (analysis)"] / base, "×",
                label="analysis time / baseline time")


def bench_recorder(topics: int, burst: float, tmp: Path, figures: Results) -> None:
    from ros_helpers import RosProbe, domain_id, start_node, stop_process
    from sensor_msgs.msg import JointState
    rate = 1000.0
    names = [f"/bench/topic_{k}" for k in range(topics)]
    rec = start_node("recorder", {"output": str(tmp / "rec_bag"), "topics": names},
                     domain=domain_id(), log_dir=tmp / "logs")
    try:
        with RosProbe(name="bench_probe") as probe:
            pubs = [probe.publisher(n, JointState) for n in names]
            for pub in pubs:
                probe.wait_for_subscribers(pub, timeout=20.0)
            time.sleep(0.5)
            idle_start, t0 = _cpu_seconds(rec.pgid), time.perf_counter()
            time.sleep(burst)
            idle = (_cpu_seconds(rec.pgid) - idle_start) / (time.perf_counter() - t0)
            msg = JointState(name=[f"arm_{i}_joint" for i in range(1, 8)], position=[0.0] * 7,
                             velocity=[0.0] * 7, effort=[0.0] * 7)
            count = int(burst * rate)
            cpu_start, start = _cpu_seconds(rec.pgid), time.perf_counter()
            late = 0
            for k in range(count):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 10 ** 9)
                for pub in pubs:
                    pub.publish(msg)
                target = start + (k + 1) / rate
                if time.perf_counter() > target + 0.002:
                    late += 1
                while time.perf_counter() < target:
                    time.sleep(0.0002)
            wall = time.perf_counter() - start
            time.sleep(0.3)
            busy = (_cpu_seconds(rec.pgid) - cpu_start) / (time.perf_counter() - start)
        os.killpg(rec.pgid, signal.SIGINT)
        rec.wait(20.0)
    finally:
        stop_process(rec)
    import json
    received = json.loads((tmp / "rec_bag" / "recorder_counts.json").read_text())["topics"]
    got = sum(v["received"] for v in received.values())
    print(f"recorder at {rate:g} Hz on {topics} topics ({topics * rate:g} msg/s) for {wall:.1f} s: "
          f"received {got}/{count * topics}; publisher late >2 ms on {late} steps")
    print(f"  recorder CPU: {100 * busy:.1f}% of one core while recording, {100 * idle:.1f}% idle; "
          f"≈ {1e6 * (busy - idle) / (topics * rate):.0f} µs CPU per message")
    figures.add("recorder_received", got, "messages", label=f"recorder: messages received of {count * topics}")
    figures.add("recorder_cpu_percent", 100 * busy, "%",
                label=f"recorder CPU while recording {topics} topics at {rate:g} Hz, % of one core")
    figures.add("recorder_cpu_us_per_message", 1e6 * (busy - idle) / (topics * rate), "µs",
                label="recorder CPU per message")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="offline run length [s]")
    parser.add_argument("--topics", type=int, default=4, help="1 kHz topics for the recorder")
    parser.add_argument("--burst", type=float, default=5.0, help="recording burst length [s]")
    parser.add_argument("--older-layout", action="store_true",
                        help="the bag as controllers before the auxiliary thinning wrote it "
                             "(tip, desired tip, direction every cycle)")
    args = parser.parse_args()
    figures = Results("bench_bag")
    with tempfile.TemporaryDirectory(prefix="lwa4-bench-bag-") as tmp:
        bench_analysis(args.duration, Path(tmp), figures, args.older_layout)
        bench_recorder(args.topics, args.burst, Path(tmp), figures)
    figures.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())

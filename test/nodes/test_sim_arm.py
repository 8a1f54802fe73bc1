"""sim_arm as a real process over real DDS (isolated domain, bounded waits).

Rates are checked loosely (± 10 %); precise timing figures are in benchmarks/bench_dds.py.
"""

import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import (RosProbe, domain_id, sim_summary, start_node, stop_process,  # noqa: E402
                         wait_until)

from lwa4_posture_control.core.offline.experiment import PAPER_Q0  # noqa: E402
from lwa4_posture_control.interface import (CLOCK_TOPIC, COMMANDS_TOPIC,  # noqa: E402
                                            JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC)
from lwa4_posture_control.nodes.qos import latched_qos, stream_qos  # noqa: E402
from lwa4_posture_control.nodes.stamps import (label_command, nanoseconds_to_stamp,  # noqa: E402
                                               stamp_to_nanoseconds, stamp_to_seconds)

JOINTS = [f"arm_{i}_joint" for i in range(1, 8)]


def _summary(proc) -> dict:
    """The counters of sim_arm's exit summary line."""
    counters = sim_summary(proc.stderr)
    assert counters, f"no summary line\n{proc.output()}"
    return counters


@pytest.fixture
def probe():
    with RosProbe(domain_id()) as p:
        yield p


def test_realtime_rate_names_clock_and_latched_description(probe, tmp_path):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    sim = start_node("sim_arm", {"mode": "realtime", "rate": 1000.0}, log_dir=tmp_path)
    try:
        states = probe.subscribe(JOINT_STATES_TOPIC, JointState, stream_qos(1000))
        clock = probe.subscribe(CLOCK_TOPIC, Clock, stream_qos(1000))
        states.wait_for(50, timeout=30, what=f"joint states\n{sim.output()}")
        time.sleep(0.3)  # let discovery and start-up settle
        states.clear()
        start = time.monotonic()
        time.sleep(2.0)
        count, elapsed = len(states), time.monotonic() - start
        rate = count / elapsed
        # The one wall-clock check of the suite. A realtime loop cannot
        # hold its rate on a machine whose cores are all busy with other work: say so, skip.
        load, cores = os.getloadavg()[0], os.cpu_count() or 1
        if not 900 <= rate <= 1100 and load >= cores:
            pytest.skip(f"machine overloaded (load {load:.1f} on {cores} cores): "
                        f"{rate:.0f} Hz over {elapsed:.2f} s says nothing about sim_arm")
        assert 900 <= rate <= 1100, f"{rate:.0f} Hz over {elapsed:.2f} s (load {load:.1f})"
        msg = states.messages[-1]
        assert list(msg.name) == JOINTS
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 7
        # at rest and braked: no command has been sent
        np.testing.assert_allclose(msg.position, PAPER_Q0, atol=1e-12)
        assert not any(msg.velocity) and not any(msg.effort)
        stamps = [stamp_to_seconds(m.clock) for m in clock.messages]
        assert len(stamps) > 100 and stamps[-1] > stamps[0] and np.all(np.diff(stamps) > 0)

        # late subscriber, transient local: still gets the URDF
        description = probe.subscribe(ROBOT_DESCRIPTION_TOPIC, String, latched_qos())
        description.wait_for(1, timeout=10, what="/robot_description (transient local)")
        assert "<robot" in description.messages[0].data and "arm_7_joint" in description.messages[0].data
    finally:
        assert stop_process(sim) == 0, sim.output()
    assert "summary:" in sim.stderr


def test_lockstep_rejects_malformed_and_stale_commands(probe, tmp_path):
    """Commands with the wrong length or NaN never move the arm; stale labels are ignored;
    the state is re-published while nobody answers; a valid answer advances one step."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    states = probe.subscribe(JOINT_STATES_TOPIC, JointState, stream_qos(1000))
    commands = probe.publisher(COMMANDS_TOPIC, Float64MultiArray, stream_qos())
    sim = start_node("sim_arm", {"mode": "lockstep", "command_timeout": 0.2}, log_dir=tmp_path)
    try:
        states.wait_for(1, timeout=30, what=f"state 0\n{sim.output()}")
        probe.wait_for_subscribers(commands, 1, timeout=10)
        stamp0 = states.messages[0].header.stamp

        def send(data, stamp=stamp0):
            msg = Float64MultiArray(data=[float(v) for v in data])
            if stamp is not None:
                label_command(msg, stamp)
            commands.publish(msg)

        send([0.0] * 6)                               # wrong length
        send([0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0])  # NaN
        send([1e3] * 7, stamp=nanoseconds_to_stamp(123_000_000))  # stale label
        wait_until(lambda: len(states) >= 3, 10, "re-published state 0")
        assert all(m.header.stamp == stamp0 for m in states.messages), "advanced on a bad command"
        for m in states.messages:
            np.testing.assert_array_equal(m.position, PAPER_Q0)
            assert not any(m.velocity)
        # an unlabeled valid command answers the latest state: exactly one step
        gravity = _gravity_torque()
        send(gravity, stamp=None)
        wait_until(lambda: any(m.header.stamp != stamp0 for m in states.messages), 10, "state 1")
        first = next(m for m in states.messages if m.header.stamp != stamp0)
        assert stamp_to_nanoseconds(first.header.stamp) == 1_000_000
        np.testing.assert_allclose(first.effort, gravity, rtol=0, atol=1e-12)
    finally:
        assert stop_process(sim) == 0, sim.output()
    counters = _summary(sim)
    assert counters["rejected"] == 2 and counters["stale"] == 1 and counters["accepted"] == 1, counters
    assert counters["steps"] == 1
    assert "rejected command" in sim.stderr


def _gravity_torque():
    from lwa4_posture_control.core.robot.model import ArmModel
    return ArmModel().gravity_torque(np.array(PAPER_Q0)).tolist()


# Controller killed (brake and resume) and bad start-up parameters: test_faults.py.

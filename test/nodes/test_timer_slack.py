"""Timer slack of the 1 kHz loops (nodes/timer_slack.py): set to 1 ns in the main thread before
the middleware starts (threads started later inherit it), in sim_arm and the controller; the
other nodes keep the system's default."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import start_node, stop_process, wait_until  # noqa: E402

SET = r"""
import threading
from lwa4_posture_control.nodes import timer_slack
before, after = timer_slack.set_timer_slack(7)
inherited = []
thread = threading.Thread(target=lambda: inherited.append(timer_slack.timer_slack()))
thread.start(); thread.join()
print(before, after, inherited[0])
"""

LINUX = Path("/proc/self/timerslack_ns").exists()


@pytest.mark.skipif(not LINUX, reason="timer slack is a Linux setting")
def test_set_timer_slack_reports_before_and_after_and_new_threads_inherit_it():
    run = subprocess.run([sys.executable, "-c", SET], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    before, after, inherited = map(int, run.stdout.split())
    assert before == int(Path("/proc/self/timerslack_ns").read_text())   # this process's
    assert (after, inherited) == (7, 7)


def test_zero_or_negative_slack_is_refused():
    from lwa4_posture_control.nodes import timer_slack
    for bad in (0, -5):
        with pytest.raises(ValueError, match="timer slack"):
            timer_slack.set_timer_slack(bad)


def _slack(pid: int) -> int:
    """The timer slack [ns] of process ``pid``'s main thread (Linux shows only that one; the
    threads it starts inherit it, the first test)."""
    return int(Path(f"/proc/{pid}/timerslack_ns").read_text())


@pytest.mark.skipif(not LINUX, reason="timer slack is a Linux setting")
@pytest.mark.parametrize("node, looped", [("sim_arm", True), ("posture_controller", True),
                                          ("human_publisher", False)])
def test_the_loop_nodes_run_at_1_ns(tmp_path, node, looped):
    pytest.importorskip("rclpy")
    proc = start_node(node, {}, log_dir=tmp_path)
    try:
        wait_until(lambda: "timer slack" in proc.stderr or proc.poll() is not None
                   or (not looped and "]: mode " in proc.stderr), 60.0,
                   f"{node}'s start-up\n{proc.output()}")
        assert proc.poll() is None, proc.output()
        default = int(Path("/proc/self/timerslack_ns").read_text())
        if looped:
            # at their default SCHED_FIFO (nodes/scheduling.py) the kernel may report an RT
            # task's slack as 0 (newer kernels give RT tasks none); at normal priority it is 1
            wait_until(lambda: "scheduling:" in proc.stderr, 60.0, f"{node}'s scheduling line")
            fifo = os.sched_getscheduler(proc.pgid) == os.SCHED_FIFO
            assert _slack(proc.pgid) in ((0, 1) if fifo else (1,)), (fifo, _slack(proc.pgid))
            assert "timer slack 1 ns (was" in proc.stderr
        else:
            assert _slack(proc.pgid) == default
            assert "timer slack" not in proc.stderr
    finally:
        stop_process(proc)

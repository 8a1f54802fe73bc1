"""Real-time priority for a 1 kHz loop process (sim_arm, posture_controller), as
ros2_control gives its controller manager's update thread.

Why: on a 2-core machine the loop shares the CPUs with the recorder, the person and the live
view. Under CFS every wake-up of the loop (a state, a command) can wait behind them, and every
publish wakes a reader that may preempt the publisher mid-cycle. SCHED_FIFO makes the loop run
as soon as it is runnable; the recorder and the viewers run in the gaps (the recorder may lag,
its history of 5000 messages per topic covers 5 s, the publishers' 1000 one second). Measured with
``benchmarks/bench_system.py`` (README "Benchmarks").

What ros2_control does (controller_manager, ``ros2_control_node``): its update thread asks for
SCHED_FIFO at ``thread_priority`` (default 50) and, when not allowed, logs one warning and runs
at normal priority; its non-real-time parts (the executor, services) stay SCHED_OTHER. Here a
whole loop process is the real-time part, so every thread of it gets the priority, its DDS
threads included (they receive the states and commands the loop waits for).

``priority`` 0 leaves the process alone (the default of the nodes: lockstep runs, the tests);
1-99 asks for SCHED_FIFO. Needs root, CAP_SYS_NICE, or an ``rtprio`` limit (limits.conf); without
it the node logs one line saying so and runs as before.
"""

from __future__ import annotations

import os

OFF = 0
MAX_PRIORITY = 99


class RealtimePriority:
    """SCHED_FIFO at ``priority`` for every thread of this process (``OFF``: nothing).

    ``active`` says whether it was granted (to every thread); ``reason`` why not.
    """

    def __init__(self, priority: int, tasks_dir: str = "/proc/self/task"):
        self.priority, self.active, self.reason = int(priority), False, ""
        if self.priority == OFF:
            return
        if not 1 <= self.priority <= MAX_PRIORITY:
            raise ValueError(f"realtime_priority must be 0 (off) or 1..{MAX_PRIORITY}, got {priority}")
        try:
            tids = [int(t) for t in os.listdir(tasks_dir)]
            param = os.sched_param(self.priority)
            for tid in tids:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
        except (OSError, AttributeError) as exc:
            self.reason = getattr(exc, "strerror", None) or str(exc)
            return
        self.active = True

    def describe(self) -> str:
        """One line for the node's start-up log."""
        if self.priority == OFF:
            return "scheduling: normal (realtime_priority 0)"
        if self.active:
            return (f"scheduling: SCHED_FIFO priority {self.priority} for every thread of this "
                    "process (realtime_priority)")
        return (f"scheduling: SCHED_FIFO {self.priority} not allowed ({self.reason}): running at "
                "normal priority, so the loop may wait behind other processes; run as root, give "
                "CAP_SYS_NICE or an rtprio limit (README), or set realtime_priority 0")


def parameter_value(params) -> int:
    """The ``realtime_priority`` parameter of a loop node, validated (``StartupError``)."""
    from . import common
    return common.number(params, "realtime_priority", minimum=OFF, maximum=MAX_PRIORITY,
                         integer=True, unit=f"SCHED_FIFO priority 1..{MAX_PRIORITY}; 0 = normal")


def hold(node, priority: int) -> RealtimePriority:
    """Ask for ``priority`` now and report it in one log line (info; warning when refused)."""
    request = RealtimePriority(priority)
    log = node.get_logger()
    (log.warning if priority != OFF and not request.active else log.info)(request.describe())
    return request

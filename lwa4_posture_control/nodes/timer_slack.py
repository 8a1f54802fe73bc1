"""Timer slack of a 1 kHz loop process: Linux ``prctl(PR_SET_TIMERSLACK)``.

Why: Linux lets a timed wait of a normal-priority thread end up to its timer slack late
(default 50 µs), so that wake-ups can be batched. A loop that waits for a deadline or a
message with a timeout (sim_arm's period, the nodes' wait sets) then wakes up late in every
period, by up to the slack. With the slack at 1 ns short sleeps end measurably sooner.
SCHED_FIFO threads have no slack (``realtime_priority``); this is what a loop at normal
priority can have without privileges.

The slack is per thread and inherited by the threads a thread creates, so ``spin.run_node``
sets it in the main thread before ``rclpy.init`` starts the middleware's threads.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache

PR_SET_TIMERSLACK = 29
PR_GET_TIMERSLACK = 30
LOOP_SLACK_NS = 1     # the smallest the kernel takes (0 would mean "the default")


@lru_cache(maxsize=1)
def _prctl():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return libc.prctl
    except (OSError, AttributeError):
        return None


def timer_slack() -> int | None:
    """This thread's timer slack [ns], None where prctl is not available (not Linux)."""
    prctl = _prctl()
    if prctl is None:
        return None
    value = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)
    return value if value >= 0 else None


def set_timer_slack(ns: int = LOOP_SLACK_NS) -> tuple[int | None, int | None]:
    """Set this thread's timer slack to ``ns`` (> 0); returns (before, after) [ns], None for
    what could not be read or set."""
    if ns <= 0:
        raise ValueError(f"timer slack must be > 0 ns, got {ns}")
    before = timer_slack()
    prctl = _prctl()
    if prctl is None or prctl(PR_SET_TIMERSLACK, int(ns), 0, 0, 0) != 0:
        return before, None
    return before, timer_slack()


def describe(before: int | None, after: int | None) -> str:
    """One line for the node's start-up log."""
    if after is None:
        return ("timer slack: not settable here (prctl PR_SET_TIMERSLACK); timed waits may end "
                f"up to {before if before is not None else 'the default'} ns late")
    return f"timer slack {after} ns (was {before} ns): timed waits end on time"

"""Real-time priority and CPU affinity for a 1 kHz loop process (sim_arm, posture_controller),
as ros2_control gives its controller manager's update thread (``thread_priority``,
``cpu_affinity``).

Why: on a 2-core machine the loop shares the CPUs with the recorder, the person and the live
view. Under CFS every wake-up of the loop (a state, a command) can wait behind them, and every
publish wakes a reader that may preempt the publisher mid-cycle. SCHED_FIFO makes the loop run
as soon as it is runnable; the recorder and the viewers run in the gaps (the recorder may lag:
its history depth and the publishers' cover seconds of it). ``benchmarks/bench_system.py``
measures the effect (``benchmarks/README.md``).

What ros2_control does (controller_manager, ``ros2_control_node``): its update thread asks for
SCHED_FIFO at ``thread_priority`` (default 50) and, when not allowed, logs one warning and runs
at normal priority; its non-real-time parts (the executor, services) stay SCHED_OTHER. Here a
whole loop process is the real-time part, so every thread of it gets the priority, its DDS
threads included (they receive the states and commands the loop waits for).

Defaults (the nodes' schemas, config/<node>.parameters.yaml), as ros2_control's: the loops
(sim_arm, posture_controller) ask for FIFO 50, the recorder for 20 (below the loops, it may lag,
never lose). ``priority`` 0 leaves the process alone (the explicit opt-out; lockstep runs:
sim_arm in lockstep asks for nothing, and ``lwa4 demo`` and the launch file give the others 0,
``LOCKSTEP_PARAMETERS``); 1-99 asks for SCHED_FIFO. Needs root, CAP_SYS_NICE, or an ``rtprio``
limit (limits.conf); without it the node logs ONE warning saying how to grant it
(``GRANT_HINT``, docs/realtime.md) and runs at normal priority, as before.

``cpu_affinity`` (CPU ids; empty, the default: every CPU) keeps every thread of the process on
those CPUs. The two loops alternate (a state, then its command), so each one pinned to a CPU of
its own finds its code and data still in that CPU's caches at every wake-up, and its DDS
threads wake on the same CPU as the thread they hand the sample to; lockstep runs complete more
cycles per second pinned (``benchmarks/bench_dds.py``), and ``lwa4 demo`` pins its lockstep
runs (``loop_cpus``). A CPU that is not there or not allowed (cgroup, ``taskset``) is dropped
with a warning; when none is left the process runs unpinned, as before. The parameters
(``realtime_priority``, ``cpu_affinity``) are checked by the node's schema.
"""

from __future__ import annotations

import os

OFF = 0
MAX_PRIORITY = 99
#: what lockstep runs give posture_controller and the recorder (sim_arm in lockstep asks for
#: nothing by itself): no deadline to keep, and two FIFO loops running flat out would starve
#: everything else
LOCKSTEP_PARAMETERS = {"realtime_priority": OFF}
#: how to allow SCHED_FIFO (the refusal warning; docs/realtime.md says more)
GRANT_HINT = ("allow it with an rtprio limit for this user (/etc/security/limits.conf: "
              "'<user> - rtprio 98', then log in again; a container: --ulimit rtprio=98 or "
              "--cap-add=SYS_NICE), or CAP_SYS_NICE for the interpreter (sudo setcap "
              "cap_sys_nice+ep <python>), or run as root; realtime_priority 0 opts out "
              "(docs/realtime.md)")


def for_every_thread(tasks_dir: str, apply, passes: int = 3) -> None:
    """``apply(tid)`` for every thread of the process. A thread that exits meanwhile is
    skipped; threads started meanwhile are caught by another pass (a thread inherits from the
    one that starts it, so once all are done, new ones are too)."""
    done = set()
    for _ in range(passes):
        tids = {int(t) for t in os.listdir(tasks_dir)} - done
        if not tids:
            return
        for tid in tids:
            try:
                apply(tid)
            except ProcessLookupError:     # the thread ended in between
                pass
        done |= tids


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
        param, done = os.sched_param(self.priority), []

        def fifo(tid):
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            done.append(tid)
        try:
            for_every_thread(tasks_dir, fifo)
        except (OSError, AttributeError) as exc:
            self.reason = getattr(exc, "strerror", None) or str(exc)
            _back_to_normal(done)   # all threads or none: no half-real-time process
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
                f"normal priority, so the loop may wait behind other processes; {GRANT_HINT}")


def _back_to_normal(tids) -> None:
    """SCHED_OTHER again for the threads a refused request had already changed."""
    param = os.sched_param(0)
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, param)
        except OSError:
            pass


def hold(node, priority: int, why_off: str = "") -> RealtimePriority:
    """Ask for ``priority`` now and report it in one log line: info, or ONE warning (with
    ``GRANT_HINT``) when refused. ``why_off``: the reason a node asks for nothing although
    ``priority`` is set (sim_arm in lockstep), logged instead."""
    log = node.get_logger()
    if why_off and priority != OFF:
        log.info(f"scheduling: normal ({why_off}; realtime_priority {priority} not used)")
        return RealtimePriority(OFF)
    request = RealtimePriority(priority)
    (log.warning if priority != OFF and not request.active else log.info)(request.describe())
    return request


class CpuAffinity:
    """Every thread of this process kept on ``cpus`` (empty: nothing changed).

    ``cpus`` holds what was granted (the requested CPUs this process may use), ``dropped`` the
    requested ones it may not; ``reason`` says why nothing was pinned, if so.
    """

    def __init__(self, cpus, tasks_dir: str = "/proc/self/task"):
        requested = tuple(dict.fromkeys(int(c) for c in cpus))
        if any(c < 0 for c in requested):
            raise ValueError(f"cpu_affinity takes CPU ids >= 0, got {list(requested)}")
        self.requested, self.cpus, self.dropped, self.reason = requested, (), (), ""
        if not requested:
            return
        allowed = os.sched_getaffinity(0)
        self.dropped = tuple(c for c in requested if c not in allowed)
        granted = tuple(c for c in requested if c in allowed)
        if not granted:
            self.reason = (f"none of CPUs {list(requested)} is available to this process "
                           f"(it may use {sorted(allowed)})")
            return
        try:
            for_every_thread(tasks_dir, lambda tid: os.sched_setaffinity(tid, granted))
        except OSError as exc:
            self.reason = exc.strerror or str(exc)
            return
        self.cpus = granted

    def describe(self) -> str:
        """One line for the node's start-up log."""
        if not self.requested:
            return "CPU affinity: every CPU (cpu_affinity [])"
        if not self.cpus:
            return f"CPU affinity {list(self.requested)} not applied ({self.reason}): running unpinned"
        line = f"CPU affinity: every thread of this process on CPU {', '.join(map(str, self.cpus))}"
        if self.dropped:
            line += (f"; CPU {', '.join(map(str, self.dropped))} of cpu_affinity not available "
                     "to this process, left out")
        return line

    @property
    def complete(self) -> bool:
        """Everything requested was granted (or nothing was requested)."""
        return not self.reason and not self.dropped


def hold_affinity(node, cpus) -> CpuAffinity:
    """Pin every thread of the process to ``cpus`` now; one log line (a warning when a CPU
    was left out or nothing could be pinned)."""
    request = CpuAffinity(cpus)
    log = node.get_logger()
    (log.info if request.complete else log.warning)(request.describe())
    return request


def loop_cpus(count: int = 2) -> list[tuple[int, ...]]:
    """One CPU of its own for each of ``count`` loop processes (sim_arm, the controller), from
    the CPUs this process may use: what ``lwa4 demo`` passes as their ``cpu_affinity``.
    Empty tuples (unpinned) when there are fewer CPUs than loops."""
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < count:
        return [()] * count
    return [(cpu,) for cpu in allowed[:count]]

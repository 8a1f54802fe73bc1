"""nodes/scheduling.py: SCHED_FIFO for every thread of a loop process when allowed, one line
with the reason when not, 0 = leave it alone; CPU affinity for every thread, unavailable CPUs
left out with a warning, [] = leave it alone; bad values are start-up errors (exit 2)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import check_startup_errors, start_node, stop_process, wait_until  # noqa: E402

from lwa4_posture_control.nodes import scheduling  # noqa: E402
from lwa4_posture_control.nodes.scheduling import OFF, CpuAffinity, RealtimePriority  # noqa: E402

# In a child process (never the test runner itself): start a second thread, ask for priority 7,
# print what the kernel reports for every thread afterwards.
CHILD = r'''
import os, threading
from lwa4_posture_control.nodes.scheduling import RealtimePriority
stop = threading.Event()
threading.Thread(target=stop.wait, daemon=True).start()
request = RealtimePriority(7)
tids = [int(t) for t in os.listdir("/proc/self/task")]
print(request.active, len(tids), sorted({(os.sched_getscheduler(t), os.sched_getparam(t).sched_priority)
                                      for t in tids}), request.reason)
stop.set()
'''


def fifo_allowed() -> bool:
    import resource
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 7


def test_off_leaves_the_process_alone_and_out_of_range_values_are_refused():
    before = os.sched_getscheduler(0)
    request = RealtimePriority(OFF)
    assert not request.active and os.sched_getscheduler(0) == before
    assert "normal" in request.describe()
    for bad in (-1, 100):
        with pytest.raises(ValueError, match="realtime_priority"):
            RealtimePriority(bad)


def test_refused_request_says_why_and_changes_nothing(monkeypatch):
    def refuse(tid, policy, param):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(scheduling.os, "sched_setscheduler", refuse)   # as for a normal user
    request = RealtimePriority(10)
    assert not request.active and request.reason == "Operation not permitted"
    assert "not allowed" in request.describe() and request.reason in request.describe()


def test_every_thread_is_reached_even_if_threads_start_or_end_meanwhile(tmp_path):
    """A thread that ends between the listing and the call is skipped (the kernel: no such
    process); one started meanwhile (by a thread not yet done) is done in the next pass."""
    (tmp_path / "11").mkdir()
    (tmp_path / "12").mkdir()
    applied = []

    def apply(tid):
        if tid == 12:
            raise ProcessLookupError(3, "No such process")   # ended meanwhile
        applied.append(tid)
        if tid == 11:
            (tmp_path / "13").mkdir()                           # started meanwhile
    scheduling.for_every_thread(str(tmp_path), apply)
    assert sorted(applied) == [11, 13]


@pytest.mark.skipif(not fifo_allowed(), reason="SCHED_FIFO not permitted for this user")
def test_every_thread_of_the_process_gets_the_priority():
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split(" ", 2)
    assert out[0] == "True", out
    assert int(out[1]) >= 2                       # the helper thread was there too
    assert out[2].startswith(f"[({os.SCHED_FIFO}, 7)]"), out


def test_bad_realtime_priority_is_a_startup_error(tmp_path):
    check_startup_errors("sim_arm", [({"realtime_priority": 100}, "parameter realtime_priority")],
                         tmp_path / "sim")
    check_startup_errors("posture_controller",
                         [({"realtime_priority": -1}, "parameter realtime_priority")],
                         tmp_path / "controller")


# In a child process: start a second thread, ask for the CPUs given as argv, print what was
# granted and the set of affinities the kernel reports for every thread afterwards.
AFFINITY_CHILD = r'''
import json, os, sys, threading
from lwa4_posture_control.nodes.scheduling import CpuAffinity
stop = threading.Event()
threading.Thread(target=stop.wait, daemon=True).start()
before = sorted(os.sched_getaffinity(0))
request = CpuAffinity([int(c) for c in sys.argv[1:]])
tids = [int(t) for t in os.listdir("/proc/self/task")]
print(json.dumps({"cpus": list(request.cpus), "dropped": list(request.dropped),
                  "complete": request.complete, "line": request.describe(), "before": before,
                  "threads": len(tids),
                  "affinities": sorted({tuple(sorted(os.sched_getaffinity(t))) for t in tids})}))
stop.set()
'''


def run_affinity_child(*cpus) -> dict:
    import json
    out = subprocess.run([sys.executable, "-c", AFFINITY_CHILD, *map(str, cpus)],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    return json.loads(out)


def missing_cpu() -> int:
    return max(os.sched_getaffinity(0)) + 1000


def test_every_thread_of_the_process_is_pinned_to_the_cpu_asked_for():
    cpu = max(os.sched_getaffinity(0))          # any CPU this test may use
    got = run_affinity_child(cpu)
    assert got["threads"] >= 2                   # the helper thread was there too
    assert got["affinities"] == [[cpu]], got
    assert got["cpus"] == [cpu] and got["complete"]
    assert f"on CPU {cpu}" in got["line"]


def test_unavailable_cpus_are_left_out_and_none_left_means_unpinned():
    cpu, missing = min(os.sched_getaffinity(0)), missing_cpu()
    partly = run_affinity_child(cpu, missing)
    assert partly["affinities"] == [[cpu]] and partly["dropped"] == [missing]
    assert not partly["complete"] and f"CPU {missing} of cpu_affinity not available" in partly["line"]
    none = run_affinity_child(missing)
    assert none["cpus"] == [] and not none["complete"]
    assert none["affinities"] == [none["before"]]          # nothing changed
    assert "not applied" in none["line"] and "unpinned" in none["line"]


def test_empty_affinity_leaves_the_process_alone_and_negative_ids_are_refused():
    before = os.sched_getaffinity(0)
    request = CpuAffinity([])
    assert request.complete and request.cpus == () and os.sched_getaffinity(0) == before
    assert "every CPU" in request.describe()
    with pytest.raises(ValueError, match="cpu_affinity"):
        CpuAffinity([0, -1])


def test_loop_cpus_gives_each_loop_a_cpu_of_its_own_or_leaves_both_unpinned(monkeypatch):
    monkeypatch.setattr(scheduling.os, "sched_getaffinity", lambda pid: {3, 1, 6})
    assert scheduling.loop_cpus() == [(1,), (3,)]
    monkeypatch.setattr(scheduling.os, "sched_getaffinity", lambda pid: {2})
    assert scheduling.loop_cpus() == [(), ()]


def test_bad_cpu_affinity_is_a_startup_error(tmp_path):
    check_startup_errors("sim_arm", [({"cpu_affinity": [0, -1]}, "parameter cpu_affinity"),
                                     ({"cpu_affinity": 1}, "parameter cpu_affinity")],
                         tmp_path / "sim")
    check_startup_errors("posture_controller",
                         [({"cpu_affinity": [-2]}, "parameter cpu_affinity"),
                          ({"cpu_affinity": 1}, "parameter cpu_affinity")],
                         tmp_path / "controller")


@pytest.mark.parametrize("name", ["sim_arm", "posture_controller"])
def test_node_pins_every_thread_its_dds_threads_included(name, tmp_path):
    """With its packaged parameter file (cpu_affinity: []) and an override, as lwa4 demo
    starts it: every thread of the node, the middleware's too, on the CPU asked for."""
    from lwa4_posture_control import resources
    cpu = max(os.sched_getaffinity(0))
    node = start_node(name, {"cpu_affinity": [cpu]},
                      params_file=resources.config_path(f"{name}.yaml"), log_dir=tmp_path)
    try:
        wait_until(lambda: f"on CPU {cpu}" in node.stderr or node.poll() is not None, 60.0,
                   f"{name}'s CPU affinity line")
        assert f"every thread of this process on CPU {cpu}" in node.stderr, node.output()
        tasks = Path(f"/proc/{node.popen.pid}/task")
        affinities = {tuple(sorted(os.sched_getaffinity(int(t.name)))) for t in tasks.iterdir()}
        threads = len(list(tasks.iterdir()))
    finally:
        stop_process(node)
    assert threads > 2, "expected the middleware's threads beside the main thread"
    assert affinities == {(cpu,)}, affinities

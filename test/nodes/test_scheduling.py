"""nodes/scheduling.py: SCHED_FIFO for every thread of a loop process when allowed, one line
with the reason when not, 0 = leave it alone; CPU affinity for every thread, unavailable CPUs
left out with a warning, [] = leave it alone; bad values are start-up errors (exit 2)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import (STARTUP_WAIT, check_startup_errors, domain_id, executable,  # noqa: E402
                         log_records, ros_args, sim_summary, start_command, start_node,
                         stop_process, wait_until)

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


# --------------------------------------------------------------------------- defaults

def test_defaults_are_fifo_50_for_the_loops_and_20_for_the_recorder_from_one_place():
    """The schemas (the one place), the packaged config files generated from them (what ros2
    run, ros2 launch and lwa4 demo start the nodes with) agree; 0 stays the opt-out lockstep
    runs get."""
    import yaml
    from lwa4_posture_control import resources
    from lwa4_posture_control.parameters.schema import node_schema
    for name, expected in (("sim_arm", 50), ("posture_controller", 50), ("recorder", 20)):
        assert node_schema(name).defaults()["realtime_priority"] == expected, name
        text = yaml.safe_load(resources.config_path(f"{name}.yaml").read_text())
        assert text[name]["ros__parameters"]["realtime_priority"] == expected, name
    assert scheduling.LOCKSTEP_PARAMETERS == {"realtime_priority": OFF}


class _Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(("info", text))

    def warning(self, text):
        self.lines.append(("warning", text))


class _Node:
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_refused_default_is_one_warning_that_says_how_to_grant_it(monkeypatch):
    calls = []

    def refuse(tid, policy, param):
        calls.append(policy)
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(scheduling.os, "sched_setscheduler", refuse)
    node = _Node()
    request = scheduling.hold(node, 50)
    assert not request.active and calls == [os.SCHED_FIFO]
    assert [level for level, _ in node.logger.lines] == ["warning"]
    text = node.logger.lines[0][1]
    for hint in ("not allowed", "Operation not permitted", "normal priority", "rtprio",
                 "CAP_SYS_NICE", "realtime_priority 0", "docs/realtime.md"):
        assert hint in text, (hint, text)


def test_lockstep_asks_for_nothing_and_does_not_warn(monkeypatch):
    def must_not_be_called(*args):
        raise AssertionError("sched_setscheduler called for a lockstep run")
    monkeypatch.setattr(scheduling.os, "sched_setscheduler", must_not_be_called)
    node = _Node()
    request = scheduling.hold(node, 50, why_off="lockstep: no deadline")
    assert not request.active and request.priority == OFF
    assert node.logger.lines == [("info", "scheduling: normal (lockstep: no deadline; "
                                          "realtime_priority 50 not used)")]
    node = _Node()
    scheduling.hold(node, OFF)                            # the explicit opt-out: info too
    assert [level for level, _ in node.logger.lines] == ["info"]


def test_a_request_refused_half_way_puts_the_threads_it_changed_back(tmp_path, monkeypatch):
    """All threads or none: a thread made FIFO before the refusal goes back to SCHED_OTHER."""
    for tid in (21, 22, 23):
        (tmp_path / str(tid)).mkdir()
    policies = {}

    def set_policy(tid, policy, param):
        if policy == os.SCHED_FIFO and len(policies) == 1:
            raise PermissionError(1, "Operation not permitted")
        policies[tid] = policy
    monkeypatch.setattr(scheduling.os, "sched_setscheduler", set_policy)
    request = RealtimePriority(30, tasks_dir=str(tmp_path))
    assert not request.active
    assert len(policies) == 1 and set(policies.values()) == {os.SCHED_OTHER}, policies


# In a child process, before exec'ing the command in argv: what an unprivileged user has.
# Root keeps CAP_SYS_NICE across exec only if it is in the bounding set: drop it from there
# (prctl PR_CAPBSET_DROP) and set RLIMIT_RTPRIO to 0, so sched_setscheduler(SCHED_FIFO) fails
# with EPERM as it does for a normal user without an rtprio limit.
NO_REALTIME = r'''
import ctypes, os, resource, sys
PR_CAPBSET_DROP, CAP_SYS_NICE = 24, 23
if os.geteuid() == 0:
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_CAPBSET_DROP, CAP_SYS_NICE, 0, 0, 0) != 0:
        sys.exit(f"prctl(PR_CAPBSET_DROP) failed: {os.strerror(ctypes.get_errno())}")
resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
os.execv(sys.argv[1], sys.argv[1:])
'''
PROBE_FIFO = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"


def without_realtime(argv: list[str]) -> list[str]:
    return [sys.executable, "-c", NO_REALTIME, *argv]


def _warnings(proc) -> list[str]:
    return [m for level, _, m in log_records(proc.stderr) if level in ("WARN", "ERROR")]


def start_refused(name: str, params: dict, domain: int, log_dir):
    """Node ``name`` with its packaged config file and ``params``, SCHED_FIFO refused by the OS."""
    from lwa4_posture_control import resources
    argv = [executable(name), *ros_args(params, resources.config_path(f"{name}.yaml"))]
    return start_command(without_realtime(argv), name, domain=domain, log_dir=log_dir)


def run_refused_loop(mode: str, steps: int, controller_params: dict, log_dir):
    """sim_arm (``mode``, ``steps`` at 1 kHz) and posture_controller, both refused SCHED_FIFO;
    returns them (stopped) and the scheduling policies of the controller's threads while it
    ran. A generous command timeout: at normal priority on a loaded machine, no brake."""
    domain = domain_id()
    controller = start_refused("posture_controller", controller_params, domain, log_dir)
    sim = None
    try:
        sim = start_refused("sim_arm", {"mode": mode, "duration": steps / 1000.0,
                                        "command_timeout": 5.0, "wait_for_subscribers": 1},
                            domain, log_dir)
        assert sim.wait(STARTUP_WAIT) == 0, sim.output() + controller.output()
        wait_until(lambda: "scheduling:" in controller.stderr, 60.0, "the controller's line")
        policies = {os.sched_getscheduler(int(t.name))
                    for t in Path(f"/proc/{controller.popen.pid}/task").iterdir()}
        assert controller.poll() is None, controller.output()
    finally:
        for proc in (sim, controller):
            if proc is not None:
                stop_process(proc)
    counters = sim_summary(sim.stderr)
    assert counters["steps"] == steps and counters["accepted"] > 0, counters
    assert counters["timeouts"] == 0, counters
    return sim, controller, policies


def test_loops_the_os_refuses_warn_once_run_at_normal_priority_and_go_on(tmp_path):
    """sim_arm and posture_controller with their packaged config files, as a user without
    CAP_SYS_NICE or an rtprio limit starts them: each logs ONE warning saying how to grant
    SCHED_FIFO, every thread stays SCHED_OTHER, and the closed loop runs its 300 steps."""
    refused = subprocess.run(without_realtime([sys.executable, "-c", PROBE_FIFO]),
                             capture_output=True, text=True, timeout=60)
    if refused.returncode == 0:
        pytest.skip("SCHED_FIFO is allowed even without CAP_SYS_NICE and an rtprio limit here")
    assert "PermissionError" in refused.stderr, refused.stderr
    sim, controller, policies = run_refused_loop("realtime", 300, {}, tmp_path)
    assert policies == {os.SCHED_OTHER}, policies
    for proc in (sim, controller):
        warned = _warnings(proc)
        assert len(warned) == 1, (proc.name, warned)
        assert "SCHED_FIFO 50 not allowed" in warned[0] and "rtprio" in warned[0], warned
        assert "Traceback" not in proc.stderr, proc.output()


def test_lockstep_the_os_refuses_does_not_warn(tmp_path):
    """sim_arm in lockstep with its config file (realtime_priority 50) and the controller with
    lockstep's parameters (0), both refused by the OS: no FIFO attempt, no warning."""
    sim, controller, policies = run_refused_loop("lockstep", 200, scheduling.LOCKSTEP_PARAMETERS,
                                                 tmp_path)
    assert policies == {os.SCHED_OTHER}, policies
    assert "scheduling: normal (lockstep" in sim.stderr, sim.output()
    assert "scheduling: normal (realtime_priority 0)" in controller.stderr, controller.output()
    for proc in (sim, controller):
        assert _warnings(proc) == [], (proc.name, _warnings(proc))

"""Process and DDS helpers for the tests that start real nodes (docs/faults.md "Lockstep and the recorder").

Import from a test under ``test/`` (no packages there, so put this directory on the path)::

    import sys; from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # test/nodes/x.py -> test/
    from ros_helpers import RosProbe, domain_id, start_node, stop_process

- ``domain_id()``: this test run's ROS_DOMAIN_ID (1..101, reserved for this process, or
  ``$LWA4_TEST_DOMAIN_ID``); ``ros_env(domain)`` the child environment (that domain and
  ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).
- ``start_node(executable, params=None, params_file=None, ...) -> NodeProcess``: a console
  script (found next to ``sys.executable`` or on PATH) started as
  ``<exe> --ros-args [--params-file F] -p k:=v ...`` in its own process group, stdout/stderr
  to files. ``start_command(argv, ...)`` the same for any command.
- ``stop_process(proc, timeout=5.0) -> returncode``: SIGINT to the group, SIGKILL after
  ``timeout``; ``NodeProcess.wait(timeout)`` fails the test with the output on timeout.
- ``NodeProcess.wait_ready(timeout=STARTUP_WAIT)``: wait for the node's start-up line
  (``READY_LINES``), so that a test's behavioural bounds do not include the start-up.
- ``check_startup_errors(name, [(params, text), ...], log_dir)``: each bad start-up parameter
  set exits 2 with one line ``<name>: error: <text>…; accepted: …``.
- ``node_lines(text)``: the non-blank lines of a node's output that are not the middleware's
  own log lines (``is_middleware_line``: Fast DDS's ``<date> <time> [CATEGORY Error] …``).
- ``RosProbe(domain)``: an in-test rclpy participant in its own context, spun in a background
  thread: ``subscribe(topic, type, qos) -> Collector`` (``.messages``, ``.wait_for(n, timeout)``),
  ``publisher(topic, type, qos)``, ``wait_for_subscribers(publisher, n)``,
  ``wait_for_publishers(collector, n)`` (matched endpoints, not just the graph).
- ``group_alive(pgid)``: whether any process of a group is left (``ps`` scan, no psutil);
  ``processes_with_env(key, value)``: live processes carrying an environment marker.
- ``signal_group(proc, sig)``: e.g. SIGKILL/SIGSTOP/SIGCONT to a node's whole group;
  ``log_records(text)``: the ``(level, logger, message)`` of each rclpy log line;
  ``sim_summary(text)``: sim_arm's exit counters; ``rss_kib(pid)``: VmRSS from /proc.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from lwa4_posture_control.app.processes import find_executable, parameter_text
from lwa4_posture_control.app.ros_domain import reserve_domain_id

DEFAULT_STOP_TIMEOUT = 5.0
# A process that outlives its bound gets SIGABRT before SIGKILL: with PYTHONFAULTHANDLER=1
# (ros_env) Python writes every thread's stack to stderr first, so a failure shows where it
# hung (two controllers once did not exit: one after its start-up error line, one after
# SIGINT; the cause was not visible without a stack).
ABORT_WAIT = 5.0
# A node's start-up (imports, the Pinocchio model, loading the compiled kernels) is not what
# the tests measure, and on a loaded 2-core machine it took > 30 s (kernels alone 21 s with
# one busy process per core and other suites running): it gets its own, generous bound.
STARTUP_WAIT = 180.0
# the line each node logs once it has started (parameters read, kernels loaded, topics made)
READY_LINES = {"sim_arm": "waiting for commands on", "posture_controller": "waiting for",
               "human_publisher": "mode ", "recorder": "recording "}


def domain_id() -> int:
    """ROS_DOMAIN_ID for this test run: ``$LWA4_TEST_DOMAIN_ID``, else one reserved for this
    process (``ros_domain.reserve_domain_id``: no other test run or demo on this machine
    uses it at the same time; a pid-derived domain alone collided now and then)."""
    env = os.environ.get("LWA4_TEST_DOMAIN_ID")
    return int(env) if env else reserve_domain_id()


def ros_env(domain: int | None = None, extra: dict | None = None) -> dict:
    """A copy of os.environ isolated to ``domain`` on localhost (unbuffered Python output)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id() if domain is None else domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("PYTHONFAULTHANDLER", "1")   # stacks on SIGABRT (see ABORT_WAIT)
    env.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")
    if extra:
        env.update(extra)
    return env


def executable(name: str) -> str:
    """Path of console script ``name``: next to sys.executable first, then PATH."""
    return find_executable(name)


format_parameter = parameter_text   # the YAML text of ``-p name:=<text>``


def ros_args(params: dict | None = None, params_file: str | os.PathLike | None = None) -> list[str]:
    """``--ros-args [--params-file F] [-p k:=v ...]`` (empty list if nothing to pass)."""
    args = []
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    for name, value in (params or {}).items():
        args += ["-p", f"{name}:={format_parameter(value)}"]
    return ["--ros-args", *args] if args else []


class NodeProcess:
    """A started process (own group) with its output in files."""

    def __init__(self, name: str, popen: subprocess.Popen, log_dir: Path):
        self.name, self.popen, self.log_dir = name, popen, log_dir
        self.pgid = popen.pid  # start_new_session=True: pid == pgid

    @property
    def stdout(self) -> str:
        return (self.log_dir / f"{self.name}.out").read_text(errors="replace")

    @property
    def stderr(self) -> str:
        return (self.log_dir / f"{self.name}.err").read_text(errors="replace")

    def output(self) -> str:
        return f"--- {self.name} stdout:\n{self.stdout}\n--- {self.name} stderr:\n{self.stderr}"

    def poll(self):
        return self.popen.poll()

    def wait(self, timeout: float) -> int:
        """Wait for exit; on timeout stop the group and fail with the output."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            stop_process(self)
            raise AssertionError(f"{self.name} did not exit within {timeout} s\n{self.output()}") \
                from None

    def stop(self, timeout: float = DEFAULT_STOP_TIMEOUT) -> int:
        return stop_process(self, timeout)

    def wait_ready(self, timeout: float = STARTUP_WAIT) -> None:
        """Wait until the node logged its start-up line (``READY_LINES[name]``); fail with
        its output if it exits first or takes longer than ``timeout``."""
        line = READY_LINES[self.name]
        deadline = time.monotonic() + timeout
        while line not in self.stderr:
            if self.popen.poll() is not None:
                raise AssertionError(f"{self.name} exited (code {self.popen.returncode}) before "
                                     f"it started\n{self.output()}")
            if time.monotonic() > deadline:
                raise AssertionError(f"{self.name} did not start within {timeout} s (no "
                                     f"{line!r} line)\n{self.output()}")
            time.sleep(0.05)


def start_command(argv: list[str], name: str, domain: int | None = None, env: dict | None = None,
                  log_dir: str | os.PathLike | None = None, cwd=None) -> NodeProcess:
    """Start ``argv`` in its own session/process group with ``ros_env(domain, env)``."""
    log_dir = Path(log_dir or tempfile.mkdtemp(prefix=f"lwa4-{name}-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    with open(log_dir / f"{name}.out", "wb") as out, open(log_dir / f"{name}.err", "wb") as err:
        popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                 env=ros_env(domain, env), cwd=cwd, start_new_session=True)
    return NodeProcess(name, popen, log_dir)


def start_node(name: str, params: dict | None = None, params_file=None, domain: int | None = None,
               env: dict | None = None, log_dir=None, extra_args=()) -> NodeProcess:
    """Start console script ``name`` with ROS parameters (see ``ros_args``)."""
    argv = [executable(name), *extra_args, *ros_args(params, params_file)]
    return start_command(argv, name, domain=domain, env=env, log_dir=log_dir)


def stop_process(proc: NodeProcess, timeout: float = DEFAULT_STOP_TIMEOUT) -> int:
    """SIGINT to the process group; after ``timeout`` SIGABRT (Python's stacks to stderr, see
    ABORT_WAIT), then SIGKILL; returns the exit code (-6 or -9 when it had to be forced)."""
    if proc.popen.poll() is None:
        _signal_group(proc.pgid, signal.SIGINT)
        try:
            proc.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            _signal_group(proc.pgid, signal.SIGABRT)
            try:
                proc.popen.wait(ABORT_WAIT)
            except subprocess.TimeoutExpired:
                _signal_group(proc.pgid, signal.SIGKILL)
                proc.popen.wait(timeout)
    # children that outlived the leader
    if group_alive(proc.pgid):
        _signal_group(proc.pgid, signal.SIGKILL)
    return proc.popen.returncode


def check_startup_errors(name: str, cases, log_dir: Path, timeout: float = 60.0) -> list:
    """Start node ``name`` once per ``(params, text)`` case (all at once) and check that each
    exits with code 2 and prints one stderr line ``<name>: error: <text>…; accepted: …``.
    Returns the processes (stopped), e.g. to inspect their output further."""
    procs = [start_node(name, params, log_dir=Path(log_dir) / str(i))
             for i, (params, _) in enumerate(cases)]
    try:
        for proc, (params, text) in zip(procs, cases):
            assert proc.wait(timeout) == 2, proc.output()
            lines = node_lines(proc.stderr)   # ours: the middleware may add its own (see there)
            assert len(lines) == 1, proc.output()
            assert lines[0].startswith(f"{name}: error: {text}"), lines
            assert "accepted:" in lines[0]
    finally:
        for proc in procs:
            stop_process(proc)
    return procs


# Fast DDS's own log line (colours stripped): ``2026-12-15 09:56:37.555 [RTPS_TRANSPORT_SHM
# Error] Failed init_port fastrtps_port7003: open_and_lock_file failed -> Function …``. Under
# load its shared-memory port lock times out (2 s, eProsima/Fast-DDS#6117) while several
# participants start at once; it logs this and takes another port. Not a line of our node's.
_MIDDLEWARE_LINE = re.compile(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d+ \[[A-Z0-9_]+ (Error|Warning|Info)\] ")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def is_middleware_line(line: str) -> bool:
    """Whether ``line`` is one of Fast DDS's own log lines (by its format, not its text)."""
    return bool(_MIDDLEWARE_LINE.match(_ANSI.sub("", line).strip()))


def node_lines(text: str) -> list[str]:
    """The non-blank lines of ``text`` that are not the middleware's log lines. Everything
    else counts, so a second line of ours, a traceback or a stray print is still seen."""
    return [line for line in text.splitlines() if line.strip() and not is_middleware_line(line)]


def _signal_group(pgid: int, sig) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def group_members(pgid: int) -> list[int]:
    """Pids (not zombies) whose process group is ``pgid``, from a ``ps`` scan."""
    out = subprocess.run(["ps", "-eo", "pid=,pgid=,stat="], capture_output=True, text=True).stdout
    members = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 3 and int(parts[1]) == pgid and not parts[2].startswith("Z"):
            members.append(int(parts[0]))
    return members


def group_alive(pgid: int) -> bool:
    return bool(group_members(pgid))


def wait_until(predicate, timeout: float, what: str, interval: float = 0.01):
    """Poll ``predicate`` until truthy (returned) or fail after ``timeout`` s naming ``what``."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


class Collector:
    """Messages received on one subscription (thread-safe append, arrival times)."""

    def __init__(self):
        self.messages, self.arrivals = [], []
        self._lock = threading.Lock()

    def __call__(self, msg):
        with self._lock:
            self.messages.append(msg)
            self.arrivals.append(time.monotonic())

    def __len__(self):
        return len(self.messages)

    def clear(self):
        with self._lock:
            self.messages.clear()
            self.arrivals.clear()

    def wait_for(self, count: int = 1, timeout: float = 10.0, what: str = "messages"):
        wait_until(lambda: len(self.messages) >= count, timeout, f"{count} {what}")
        return self.messages


class RosProbe:
    """An rclpy participant inside the test process, in its own context and domain."""

    def __init__(self, domain: int | None = None, name: str = "lwa4_test_probe"):
        self.domain, self.name = (domain_id() if domain is None else domain), name

    def __enter__(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(self.name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        return self

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # context shut down under us
                break

    def subscribe(self, topic: str, msg_type, qos=None) -> Collector:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        collector = Collector()
        qos = qos or QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        collector.subscription = self.node.create_subscription(msg_type, topic, collector, qos)
        return collector

    def wait_for_publishers(self, collector, count: int = 1, timeout: float = 10.0):
        """Wait until ``count`` publishers are matched with ``collector``'s subscription."""
        sub = collector.subscription
        wait_until(lambda: sub.get_publisher_count() >= count, timeout,
                   f"{count} publisher(s) matched on {sub.topic_name}")

    def publisher(self, topic: str, msg_type, qos=None):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        qos = qos or QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 10.0):
        wait_until(lambda: publisher.get_subscription_count() >= count, timeout,
                   f"{count} subscriber(s) on {publisher.topic_name}")

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        return False



def processes_with_env(key: str, value: str) -> list[int]:
    """Live pids (not zombies) whose environment has ``key=value`` (a marker set for a test,
    inherited by every descendant whatever its process group), from /proc."""
    wanted = f"{key}={value}".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if wanted not in (entry / "environ").read_bytes().split(b"\0"):
                continue
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            pids.append(int(entry.name))
    return pids


def signal_group(proc: NodeProcess, sig) -> None:
    """Send ``sig`` to the process group of ``proc`` (no error if it is gone)."""
    _signal_group(proc.pgid, sig)


def log_records(text: str) -> list[tuple[str, str, str]]:
    """``(level, logger, message)`` of each rclpy console line ``[LEVEL] [time] [logger]: msg``."""
    records = []
    for line in text.splitlines():
        if not line.startswith("["):
            continue
        parts = line.split("] ", 3)
        if len(parts) < 3 or not parts[2].startswith("["):
            continue
        level = parts[0].lstrip("[")
        logger, _, message = parts[2].partition("]: ")
        if len(parts) == 4:
            message = message + "] " + parts[3] if message else parts[3]
        records.append((level, logger.lstrip("["), message))
    return records


def sim_summary(text: str) -> dict:
    """The counters of sim_arm's exit line ``summary: accepted N, rejected N, ...;`` ({} if none)."""
    for line in text.splitlines():
        if "summary:" in line:
            body = line.split("summary:", 1)[1].split(";", 1)[0]
            return {k: int(v) for k, v in (item.strip().rsplit(" ", 1) for item in body.split(","))}
    return {}


def rss_kib(pid: int) -> int | None:
    """Resident set size (VmRSS, KiB) of ``pid`` from /proc/<pid>/status; None if gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None

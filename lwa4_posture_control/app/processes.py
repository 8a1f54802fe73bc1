"""The processes of one run of the system (``lwa4 demo`` and its live view): where the node
executables are, their environment (a private ROS_DOMAIN_ID), their command lines with
parameter overrides, and a ``Group`` that starts each node in its own process group and ends
every one of them."""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .. import resources
from ..errors import Lwa4Error
from .ros_domain import reserve_domain_id

NODES = ("recorder", "human_publisher", "posture_controller", "sim_arm")
VIEW_NODES = ("foxglove_server",)   # --live (app/live.py)
DEFAULT_OBJECTIVES = ("minimize_force", "maximize_force")
STOP_TIMEOUT_S = 10.0            # SIGINT -> SIGKILL


class DemoError(Lwa4Error):
    """A node failed to start or the run did not complete."""


@dataclass
class Process:
    name: str
    popen: subprocess.Popen
    log: Path

    def tail(self, lines: int = 5) -> str:
        try:
            text = self.log.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "\n".join("    " + line for line in text[-lines:])


def find_executable(name: str) -> str:
    """Console script ``name`` next to ``sys.executable``, else on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which(name)
    if found is None:
        raise DemoError(f"{name}: executable not found next to {sys.executable} nor on PATH "
                        "(install the package: pip install .)")
    return found


def have_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:
        return False


def environment() -> dict:
    env = dict(os.environ)
    if not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(reserve_domain_id())   # no other demo or test run uses it
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def parameter_text(value) -> str:
    """A value as the YAML text of ``-p name:=<text>`` (lists, quoted strings, raw text)."""
    if isinstance(value, _Raw):
        return str(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(parameter_text(v) for v in value) + "]"
    if isinstance(value, str) and (value == "" or ":" in value or " " in value):
        return "'" + value.replace("'", "''") + "'"
    return str(value)


def parse_overrides(items) -> dict:
    """``["node.param=value", ...]`` -> ``{node: {param: value_text}}`` (DemoError if malformed)."""
    result = {name: {} for name in NODES + VIEW_NODES}
    for item in items or ():
        target, eq, value = item.partition("=")
        node, dot, param = target.partition(".")
        if not eq or not dot or not param or node not in result:
            raise DemoError(f"--set {item!r}: expected NODE.PARAM=VALUE with NODE one of "
                            f"{', '.join(result)}")
        result[node][param] = _Raw(value)
    return result


class _Raw(str):
    """A parameter value given as YAML text (passed through unchanged)."""


def node_command(name: str, overrides: dict, params_files=()) -> list[str]:
    argv = [find_executable(name), "--ros-args", "--params-file", str(resources.config_path(f"{name}.yaml"))]
    for path in params_files:   # later files override earlier ones
        argv += ["--params-file", str(path)]
    for key, value in overrides.items():
        argv += ["-p", f"{key}:={parameter_text(value)}"]
    return argv


class Group:
    """The processes of one run; ``stop()`` ends every one of them (idempotent)."""

    def __init__(self, env: dict, log_dir: Path, user_overrides: dict | None = None):
        self.env, self.log_dir, self.processes = env, log_dir, []
        self.user_overrides = user_overrides or {}

    def start(self, name: str, overrides: dict, params_files=()) -> Process:
        # the demo's own settings (output, objective, mode, duration, ...) take precedence
        argv = node_command(name, {**self.user_overrides.get(name, {}), **overrides}, params_files)
        log = self.log_dir / f"{name}.log"
        with open(log, "wb") as fh:
            popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                                     env=self.env, start_new_session=True)
        process = Process(name, popen, log)
        self.processes.append(process)
        return process

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> None:
        for process in self.processes:
            if process.popen.poll() is None:
                _killpg(process.popen.pid, signal.SIGINT)
        deadline = time.monotonic() + timeout
        for process in self.processes:
            try:
                process.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"lwa4 demo: {process.name} did not stop within {timeout:g} s: killed",
                      file=sys.stderr)
        for process in self.processes:
            _killpg(process.popen.pid, signal.SIGKILL)   # the group, including any children
            process.popen.wait()


def _killpg(pgid: int, sig) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def terminate(signum, frame):
    """A SIGTERM handler: end the run as Ctrl-C does (the groups are stopped on the way out)."""
    raise KeyboardInterrupt

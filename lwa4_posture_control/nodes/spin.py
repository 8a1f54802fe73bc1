"""Small helpers shared by the nodes (ROS-facing, no control maths).

Contents
--------
Topic names (re-exported from ``layout``, DESIGN.md "Interface contract") and QoS:
    ``JOINT_STATES_TOPIC``, ``COMMANDS_TOPIC``, ``CLOCK_TOPIC``, ``ROBOT_DESCRIPTION_TOPIC``,
    ``HUMAN_POSITION_TOPIC``, …; ``stream_qos()`` (reliable, keep-last 1000) and ``latched_qos()``
    (reliable, transient-local, depth 1).

Parameters and the start-up error rule:
    ``StartupError(parameter, reason, accepted)`` -> printed by ``run_node`` as ONE line
    ``<node>: error: parameter <name>: <reason>; accepted: <accepted>`` and exit code 2.
    ``declare_parameters(node, defaults) -> dict`` declares every key (dynamic typing, so
    ``-p rate:=1000`` and ``rate:=1000.0`` both work) and returns plain Python values.
    Validators raising ``StartupError``: ``number``, ``choice``, ``vector``, ``string_list``,
    ``boolean``, ``text``; ``startup_error_from(exc)`` turns a core ``InvalidInput`` whose
    message starts with ``parameter <name> ...`` into a ``StartupError``.

Main wrapper:
    ``run_node(node_factory, node_name, args=None) -> int`` (rclpy init/shutdown, SIGINT and
    SIGTERM -> clean stop, StartupError/Lwa4Error -> one line + 2). A node may define
    ``run(stop_event) -> int`` for its own loop (else it is spun), ``exit_code`` (set it to stop
    the default spin with that code) and ``on_shutdown()`` (e.g. a summary log line).

Stamps and the command label:
    ``stamp_to_nanoseconds``, ``stamp_to_seconds``, ``nanoseconds_to_stamp``,
    ``seconds_to_nanoseconds``; ``state_stamp_label(stamp_or_ns)``,
    ``parse_state_stamp_label(label) -> int | None``, ``label_command(msg, stamp, n)``,
    ``command_state_stamp(msg) -> int | None``.
"""

from __future__ import annotations

import gc
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..errors import Lwa4Error
from . import timer_slack

# Topic names, the diagnostics' names and the command label live in the ROS-free
# ``interface`` module (the analysis reads them too); re-exported here for the nodes.
from ..interface import (  # noqa: F401  (re-exports)
                         CLOCK_TOPIC, COMMANDS_TOPIC, CONTACT_NAMES, CONTACT_TOPIC,
                         DIAGNOSTIC_NAMES, DIAGNOSTICS_TOPIC, HUMAN_BODY_POINTS_TOPIC,
                         HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC, MARKERS_TOPIC,
                         ROBOT_DESCRIPTION_TOPIC, SPEED_LIMIT_DIAGNOSTICS, SPEED_SCALING_TOPIC,
                         STATE_STAMP_PREFIX, auxiliary_slot, command_state_stamp,
                         labels_state_stamp, parse_state_stamp_label)
from ..interface import state_stamp_label as _ns_label

STREAM_DEPTH = 1000   # 1 s at 1 kHz: a starved reliable reader (the recorder) can still catch up
_NS = 1_000_000_000


# --------------------------------------------------------------------------- start-up

def warm_up_kernels(node) -> None:
    """Compile or load the core's kernels now (``core.offline.warmup``), not in the first control
    cycle: loading them takes ~0.3–1 s, which would make the first few hundred 1 kHz cycles
    late. Concurrent node starts take turns (the first compiles, the others load)."""
    from ..core.numerics import jit
    from ..core.offline.warmup import warm_up
    seconds = warm_up(announce=node.get_logger().info)   # the first compile is announced
    how = "compiled" if jit.COMPILED else "numba not available: plain Python, ~0.6 ms per cycle"
    node.get_logger().info(f"control kernels ready in {seconds:.1f} s ({how})")


# --------------------------------------------------------------------------- QoS

def stream_qos(depth: int = STREAM_DEPTH):
    """Reliable, volatile, keep-last ``depth`` (/joint_states, commands, diagnostics)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos():
    """Reliable, transient-local, depth 1 (/robot_description): late subscribers get it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


# --------------------------------------------------------------------------- parameters

class StartupError(Lwa4Error):
    """A bad start-up parameter. ``run_node`` prints ``line(node_name)`` and exits 2.

    Args:
        parameter: the parameter's name (dotted for nested keys).
        reason: what is wrong, e.g. ``"must be > 0, got -5.0"``.
        accepted: what would be accepted, e.g. ``"a number > 0 (Hz)"`` or ``"realtime, lockstep"``.
    """

    def __init__(self, parameter: str, reason: str, accepted: str = ""):
        self.parameter, self.reason, self.accepted = parameter, reason, accepted
        super().__init__(self.line(None))

    def line(self, node_name: str | None) -> str:
        head = f"{node_name}: error: " if node_name else ""
        tail = f"; accepted: {self.accepted}" if self.accepted else ""
        return _one_line(f"{head}parameter {self.parameter}: {self.reason}{tail}")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def startup_error_from(exc: Exception, parameter: str | None = None,
                       accepted: str = "") -> StartupError:
    """A ``StartupError`` from a core exception (e.g. ``ControllerConfig.from_parameters``).

    The parameter name is ``parameter`` if given, else taken from a message of the form
    ``parameter <name> <reason>``, else ``"?"``.
    """
    message = _one_line(exc)
    words = message.split(" ", 2)
    if parameter is None and len(words) >= 2 and words[0] == "parameter":
        parameter = words[1].rstrip(":")
        message = words[2] if len(words) == 3 else "invalid"
    return StartupError(parameter or "?", message, accepted)


def declare_parameters(node, defaults: Mapping[str, Any]) -> dict[str, Any]:
    """Declare each ``name: default`` on ``node`` and return ``{name: value}``.

    Dynamic typing is allowed (the validators below check types), so an integer given for a
    float parameter is not an rclpy error. ``None`` or ``[]`` defaults declare an unset
    parameter (returned as the default). Array values are returned as Python lists.
    """
    from rcl_interfaces.msg import ParameterDescriptor
    descriptor = ParameterDescriptor(dynamic_typing=True)
    values = {}
    for name, default in defaults.items():
        initial = None if default is None or (isinstance(default, (list, tuple)) and not default) \
            else (list(default) if isinstance(default, tuple) else default)
        try:
            param = node.declare_parameter(name, initial, descriptor)
        except Exception as exc:  # rclpy raises several types for a malformed override
            raise StartupError(name, f"cannot be read ({_one_line(exc)})") from None
        value = param.value
        if value is None:
            value = default
        elif not isinstance(value, (str, bytes)) and hasattr(value, "__len__"):
            value = list(value)
        values[name] = value
    return values


def number(params: Mapping[str, Any], name: str, *, minimum: float | None = None,
           exclusive_minimum: bool = False, maximum: float | None = None,
           integer: bool = False, unit: str = "") -> float:
    """``params[name]`` as a finite float (or int) within bounds, else ``StartupError``."""
    bounds = []
    if minimum is not None:
        bounds.append(f"{'>' if exclusive_minimum else '>='} {minimum:g}")
    if maximum is not None:
        bounds.append(f"<= {maximum:g}")
    accepted = f"{'an integer' if integer else 'a finite number'}{' ' if bounds else ''}" \
               f"{' and '.join(bounds)}{f' ({unit})' if unit else ''}"
    value = params[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StartupError(name, f"must be a number, got {value!r}", accepted)
    if not math.isfinite(value) or (integer and value != int(value)):
        raise StartupError(name, f"invalid value {value!r}", accepted)
    if minimum is not None and (value < minimum or (exclusive_minimum and value == minimum)):
        raise StartupError(name, f"out of range: {value!r}", accepted)
    if maximum is not None and value > maximum:
        raise StartupError(name, f"out of range: {value!r}", accepted)
    return int(value) if integer else float(value)


def choice(params: Mapping[str, Any], name: str, choices: Sequence[str]) -> str:
    """``params[name]`` if it is one of ``choices``, else ``StartupError``."""
    value = params[name]
    if not isinstance(value, str) or value not in choices:
        raise StartupError(name, f"unknown value {value!r}", ", ".join(choices))
    return value


def vector(params: Mapping[str, Any], name: str, size: int | None = None,
           unit: str = "") -> list[float]:
    """``params[name]`` as a list of finite floats (of length ``size``), else ``StartupError``."""
    value = params[name]
    what = f"{size} finite numbers" if size is not None else "a list of finite numbers"
    accepted = what + (f" ({unit})" if unit else "")
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise StartupError(name, f"must be a list, got {value!r}", accepted)
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
           for v in value):
        raise StartupError(name, f"must hold finite numbers, got {list(value)!r}", accepted)
    if size is not None and len(value) != size:
        raise StartupError(name, f"has {len(value)} values, expected {size}", accepted)
    return [float(v) for v in value]


def string_list(params: Mapping[str, Any], name: str, non_empty: bool = True,
                unique: bool = True) -> list[str]:
    """``params[name]`` as a list of strings, else ``StartupError``."""
    value = params[name]
    accepted = "a list of distinct names"
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise StartupError(name, f"must be a list of names, got {value!r}", accepted)
    if non_empty and not value:
        raise StartupError(name, "is empty", accepted)
    if unique and len(set(value)) != len(value):
        raise StartupError(name, f"has duplicates: {list(value)!r}", accepted)
    return list(value)


def boolean(params: Mapping[str, Any], name: str) -> bool:
    """``params[name]`` as a bool, else ``StartupError``."""
    value = params[name]
    if not isinstance(value, bool):
        raise StartupError(name, f"must be true or false, got {value!r}", "true, false")
    return value


def text(params: Mapping[str, Any], name: str) -> str:
    """``params[name]`` as a string, else ``StartupError``."""
    value = params[name]
    if not isinstance(value, str):
        raise StartupError(name, f"must be a string, got {value!r}", "a string")
    return value


# --------------------------------------------------------------------------- main wrapper

def run_node(node_factory: Callable[[], Any], node_name: str, args: Sequence[str] | None = None,
             timer_slack_ns: int | None = None) -> int:
    """Run one node process; returns the exit code (use ``sys.exit(run_node(...))``).

    - ``rclpy.init(args)`` with rclpy's own signal handlers disabled; SIGINT/SIGTERM set a
      ``threading.Event`` (a second signal raises KeyboardInterrupt).
      The default spin serves subscriptions and timers through a reusable wait set (see
      ``_spin``); services and other entities every ``SLOW_PATH_PERIOD_S``.
    - ``timer_slack_ns`` (the 1 kHz loops: ``timer_slack.LOOP_SLACK_NS``): the main thread's
      timer slack, set before ``rclpy.init`` so the middleware's threads inherit it, and
      logged by the node once it exists (nodes/timer_slack.py).
    - ``node_factory()`` builds the node; ``StartupError`` -> its one line, exit 2; any other
      ``Lwa4Error`` (or a malformed ``--ros-args``) -> ``<node>: error: <message>``, exit 2.
    - Then the start-up objects are frozen for the garbage collector
      (``freeze_startup_objects``: no 45 ms full collection in the loop).
    - If the node has ``run(stop_event) -> int | None`` it is called (its own loop; it must
      return soon after ``stop_event`` is set). Otherwise the node is spun (``_spin``) until a
      signal or until it sets ``node.exit_code``.
    - Finally ``node.on_shutdown()`` (if defined), ``destroy_node()``, ``rclpy.try_shutdown()``.
    Exit code: the one returned/set by the node, 0 after a signal.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    stop = threading.Event()
    previous = {}

    def _handler(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, _handler)
    node = None
    slack = None
    if timer_slack_ns is not None:
        slack = timer_slack.set_timer_slack(timer_slack_ns)
    try:
        try:
            rclpy.init(args=list(sys.argv if args is None else args),
                       signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # e.g. a missing --params-file or malformed --ros-args
            print(f"{node_name}: error: invalid ROS arguments: {_one_line(exc)}", file=sys.stderr)
            return 2
        try:
            node = node_factory()
        except StartupError as exc:
            print(exc.line(node_name), file=sys.stderr)
            return 2
        except Lwa4Error as exc:
            print(f"{node_name}: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        if slack is not None:
            node.get_logger().info(timer_slack.describe(*slack))
        freeze_startup_objects()
        if hasattr(node, "run"):
            code = node.run(stop)
        else:
            code = _spin(node, stop)
        return int(code or 0)
    except KeyboardInterrupt:
        return 0
    finally:
        if node is not None:
            try:
                if hasattr(node, "on_shutdown"):
                    node.on_shutdown()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


SLOW_PATH_PERIOD_S = 1.0   # guard conditions, QoS events, waitables: via the executor


def freeze_startup_objects() -> int:
    """Collect once, then move every object made so far (the loaded libraries, the node) out
    of the cyclic garbage collector's reach (``gc.freeze``); returns how many were frozen.
    A full collection otherwise scans them all: ~127 000 objects in the controller, ~45 ms
    here, a pause of 45 control periods whenever the collector decides on one. With them
    frozen it scans only what the run made (~0.03 ms)."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def _spin(node, stop: threading.Event) -> int:
    """Spin ``node`` until ``stop`` or ``node.exit_code``.

    Subscriptions, timers and services (the parameter services: ``ros2 param set``) go through
    one reusable wait set with direct takes (rclpy's executor rebuilds its wait set and a task
    per message, ~0.2-0.7 ms per call on this class of machine: too much at 1 kHz, and a call
    that overlaps a state delays its answer). Everything else (guard conditions, QoS events,
    other waitables) is served by a SingleThreadedExecutor every ``SLOW_PATH_PERIOD_S``, right
    after a subscription callback when one comes (the gap before the next message). Callbacks
    run in this thread, one at a time, as with the executor. Coroutine callbacks are not
    supported on the fast path.

    A node with ``spin_first_topics`` (topic names) has those subscriptions taken first after
    each wake-up: the controller's state is answered before the person's topics are even
    looked at (each empty take costs a few µs on the path from state to command).

    A node with ``clock_poll_period`` (s, wall) set reads its /clock subscription (rclpy's
    TimeSource on ``use_sim_time``) by polling instead of waking on every message: at most
    every ``clock_poll_period`` the newest /clock is taken (older ones are dropped, the
    subscription is keep-last 1 anyway) before the timers are checked. sim_arm publishes
    /clock at 1 kHz; a node that only needs the time for a 30 Hz timer paid ~0.13 ms of CPU per
    message for the wake-up and the Python callback (bench_system.py).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.subscription import Subscription
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    perf = time.perf_counter
    entities = None
    next_slow = 0.0
    worked = False          # a subscription callback ran in the last iteration
    clock_poll = getattr(node, "clock_poll_period", None)
    try:
        while not stop.is_set() and rclpy.ok(context=node.context) \
                and getattr(node, "exit_code", None) is None:
            subs, timers, services = list(node.subscriptions), list(node.timers), list(node.services)
            if entities != (subs, timers, services):
                entities = (subs, timers, services)
                wait_set = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                                          node.context.handle)
                first = getattr(node, "spin_first_topics", ())
                subs = sorted(subs, key=lambda sub: sub.topic_name not in first)   # stable
                takes = [(sub.handle, sub.msg_type, sub.raw, sub.callback,
                          sub._callback_type is Subscription.CallbackType.MessageOnly)
                         for sub in subs]
                polled = [t for t, sub in zip(takes, subs)
                          if clock_poll and sub.topic_name == CLOCK_TOPIC]
                takes = [t for t in takes if t not in polled]
            now = perf()
            # The slow path (~0.2-0.7 ms here) runs right after a callback when it is due, so it
            # fills the gap before the next 1 kHz message instead of delaying one; without
            # traffic it runs one period late at the latest.
            if now >= next_slow and (worked or now >= next_slow + SLOW_PATH_PERIOD_S):
                next_slow = now + SLOW_PATH_PERIOD_S
                executor.spin_once(timeout_sec=0.0)
                worked = False
                continue
            wait_set.clear_entities()
            for handle, *_ in takes:
                wait_set.add_subscription(handle)
            for timer in timers:
                wait_set.add_timer(timer.handle)
            for service in services:
                wait_set.add_service(service.handle)
            wake = next_slow if now < next_slow else next_slow + SLOW_PATH_PERIOD_S
            wait_set.wait(int(max(0.0, min(wake - now, clock_poll if polled else 0.1)) * 1e9))
            worked = False
            for handle, msg_type, raw, callback, _ in polled:   # the newest /clock only
                newest = None
                while (taken := handle.take_message(msg_type, raw)) is not None:
                    newest = taken
                if newest is not None:
                    callback(newest[0])
            for handle, msg_type, raw, callback, message_only in takes:
                while (taken := handle.take_message(msg_type, raw)) is not None:
                    worked = True
                    if message_only:
                        callback(taken[0])
                    else:
                        callback(*taken)
            for timer in timers:
                if timer.handle.is_timer_ready():
                    timer.handle.call_timer()
                    timer.callback()
            if services:
                ready = wait_set.get_ready_entities("service")
                for service in services:
                    if service.handle.pointer in ready:
                        _serve(service)
    except ExternalShutdownException:
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown()
    return getattr(node, "exit_code", None) or 0


def _serve(service) -> None:
    """One request of ``service`` answered in this thread (what rclpy's executor does)."""
    request, header = service.handle.service_take_request(service.srv_type.Request)
    if header is not None:
        service.send_response(service.callback(request, service.srv_type.Response()), header)


# --------------------------------------------------------------------------- stamps

def stamp_to_nanoseconds(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * _NS + stamp.nanosec


def stamp_to_seconds(stamp) -> float:
    """builtin_interfaces/Time -> seconds, as ``ns / 1e9`` (one rounding), so a stamp of
    k·10⁶ ns gives exactly the double ``k / 1000.0`` the offline runner uses."""
    return (stamp.sec * _NS + stamp.nanosec) / 1e9


def seconds_to_nanoseconds(t: float) -> int:
    """Seconds -> nearest integer nanoseconds."""
    return int(round(t * 1e9))


def nanoseconds_to_stamp(ns: int, stamp=None):
    """Integer nanoseconds -> builtin_interfaces/Time (filled into ``stamp`` if given)."""
    if stamp is None:
        from builtin_interfaces.msg import Time
        stamp = Time()
    stamp.sec, stamp.nanosec = divmod(int(ns), _NS)
    return stamp


# --------------------------------------------------------------------------- command label

def state_stamp_label(stamp) -> str:
    """``state_stamp:<sec>.<nanosec:09d>`` for a Time message or integer nanoseconds."""
    return _ns_label(stamp if isinstance(stamp, int) else stamp_to_nanoseconds(stamp))


def label_command(msg, stamp, n: int | None = None):
    """Mark Float64MultiArray ``msg`` as the answer to the state stamped ``stamp`` (Time or
    ns): ``layout.dim = [MultiArrayDimension(label, size=n, stride=n)]``, ``data_offset = 0``.
    ``n`` defaults to ``len(msg.data)``. Returns ``msg``."""
    from std_msgs.msg import MultiArrayDimension
    size = len(msg.data) if n is None else int(n)
    msg.layout.dim = [MultiArrayDimension(label=state_stamp_label(stamp), size=size, stride=size)]
    msg.layout.data_offset = 0
    return msg

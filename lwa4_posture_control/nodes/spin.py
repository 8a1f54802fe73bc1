"""A node process's main loop: ``run_node`` (rclpy init/shutdown, signals, the one-line
start-up errors) and the spin loop it serves the node with.

``run_node(node_factory, node_name, args=None) -> int``: SIGINT and SIGTERM -> clean stop,
``StartupError``/``Lwa4Error`` -> one line + exit 2. A node may define ``run(stop_event) -> int``
for its own loop (else it is spun), ``exit_code`` (set it to stop the default spin with that
code) and ``on_shutdown()`` (e.g. a summary log line).
"""

from __future__ import annotations

import gc
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from ..errors import Lwa4Error
from ..interface import CLOCK_TOPIC
from . import dds_profile, timer_slack
from ..parameters import ParameterError
from ..parameters.schema import one_line


def warm_up_kernels(node) -> None:
    """Compile or load the core's kernels now (``core.offline.warmup``), not in the first
    control cycle: loading them takes far longer than a 1 kHz period, so the first cycles
    would be late. Concurrent node starts take turns (the first compiles, the others load)."""
    from ..core.numerics import jit
    from ..core.offline.warmup import warm_up
    seconds = warm_up(announce=node.get_logger().info)   # the first compile is announced
    how = "compiled" if jit.COMPILED else "numba not available: plain Python, slower cycles"
    node.get_logger().info(f"control kernels ready in {seconds:.1f} s ({how})")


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
    - The package's Fast DDS profile (nodes/dds_profile.py: a 0.1 s heartbeat, so a reader's
      missed samples are resent at once), set before ``rclpy.init`` unless the user has one.
    - ``node_factory()`` builds the node; ``ParameterError`` (``StartupError``) -> its one
      line, exit 2; any other
      ``Lwa4Error`` (or a malformed ``--ros-args``) -> ``<node>: error: <message>``, exit 2.
    - Then the start-up objects are frozen for the garbage collector
      (``freeze_startup_objects``: no full collection of them in the loop).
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
    dds_profile.use_package_profile()
    try:
        try:
            rclpy.init(args=list(sys.argv if args is None else args),
                       signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # e.g. a missing --params-file or malformed --ros-args
            print(f"{node_name}: error: invalid ROS arguments: {one_line(exc)}", file=sys.stderr)
            return 2
        try:
            node = node_factory()
        except ParameterError as exc:   # a StartupError or a schema's own
            print(exc.line(node_name), file=sys.stderr)
            return 2
        except Lwa4Error as exc:
            print(f"{node_name}: error: {one_line(exc)}", file=sys.stderr)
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
    A full collection otherwise scans them all (the controller holds over a hundred thousand),
    a pause of many control periods whenever the collector decides on one; with them frozen
    it scans only what the run made."""
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def _entity_lists(node) -> tuple:
    """The node's subscriptions, timers and services as the lists rclpy keeps them (compared
    by identity each iteration: no copies), or copies where a future rclpy hides them."""
    try:
        return node._subscriptions, node._timers, node._services
    except AttributeError:
        return list(node.subscriptions), list(node.timers), list(node.services)


def _spin(node, stop: threading.Event) -> int:
    """Spin ``node`` until ``stop`` or ``node.exit_code``.

    Subscriptions, timers and services (the parameter services: ``ros2 param set``) go through
    one reusable wait set with direct takes (rclpy's executor rebuilds its wait set and a task
    per message: a large part of a 1 kHz period, and a call that overlaps a state delays its
    answer). Only the subscriptions the wait set reports ready are taken (an empty take is a
    call through rcl and the middleware: at 1 kHz the controller's person topics cost two
    per cycle). The entity lists are compared with the node's own lists, not copied, each
    wake-up. Everything else (guard conditions, QoS events,
    other waitables) is served by a SingleThreadedExecutor every ``SLOW_PATH_PERIOD_S``, right
    after a subscription callback when one comes (the gap before the next message). Callbacks
    run in this thread, one at a time, as with the executor. Coroutine callbacks are not
    supported on the fast path.

    A node with ``spin_first_topics`` (topic names) has those subscriptions taken first after
    each wake-up: the controller's state is answered before the person's topics are even
    looked at.

    A node with ``clock_poll_period`` (s, wall) set reads its /clock subscription (rclpy's
    TimeSource on ``use_sim_time``) by polling instead of waking on every message: at most
    every ``clock_poll_period`` (or ``node.clock_poll_timeout()`` s, when the node has that
    method: e.g. until its next timer is due) the newest /clock is taken before the timers are
    checked. The polled takes are serialized and only the newest is deserialized and handed to
    the callback (the subscription is keep-last 1 anyway). sim_arm publishes /clock at 1 kHz;
    a node that only needs the time for a 30 Hz timer would pay a wake-up and a Python
    callback per message.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.serialization import deserialize_message
    from rclpy.subscription import Subscription
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    perf = time.perf_counter
    seen = None             # copies of the entity lists the wait set was built for
    next_slow = 0.0
    worked = False          # a subscription callback ran in the last iteration
    clock_poll = getattr(node, "clock_poll_period", None)
    poll_timeout = getattr(node, "clock_poll_timeout", None) if clock_poll else None
    try:
        while not stop.is_set() and rclpy.ok(context=node.context) \
                and getattr(node, "exit_code", None) is None:
            current = _entity_lists(node)
            if seen is None or any(a != b for a, b in zip(current, seen)):
                seen = tuple(list(entities) for entities in current)
                subs, timers, services = seen
                wait_set = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                                          node.context.handle)
                first = getattr(node, "spin_first_topics", ())
                ordered = sorted(subs, key=lambda sub: sub.topic_name not in first)   # stable
                polled = [(sub.handle, sub.msg_type, sub.callback) for sub in ordered
                          if clock_poll and sub.topic_name == CLOCK_TOPIC]
                takes = [(sub.handle, sub.handle.pointer, sub.msg_type, sub.raw, sub.callback,
                          sub._callback_type is Subscription.CallbackType.MessageOnly)
                         for sub in ordered
                         if not (clock_poll and sub.topic_name == CLOCK_TOPIC)]
                timer_handles = [(timer.handle, timer.callback) for timer in timers]
                service_pointers = [(service, service.handle.pointer) for service in services]
                handles = ([t[0] for t in takes], [t[0] for t in timer_handles],
                           [service.handle for service in services])
            now = perf()
            # The slow path (the executor's) runs right after a callback when it is due, so it
            # fills the gap before the next 1 kHz message instead of delaying one; without
            # traffic it runs one period late at the latest.
            if now >= next_slow and (worked or now >= next_slow + SLOW_PATH_PERIOD_S):
                next_slow = now + SLOW_PATH_PERIOD_S
                executor.spin_once(timeout_sec=0.0)
                worked = False
                continue
            wait_set.clear_entities()
            for handle in handles[0]:
                wait_set.add_subscription(handle)
            for handle in handles[1]:
                wait_set.add_timer(handle)
            for handle in handles[2]:
                wait_set.add_service(handle)
            wake = next_slow if now < next_slow else next_slow + SLOW_PATH_PERIOD_S
            timeout = 0.1
            if polled:
                timeout = clock_poll if poll_timeout is None else poll_timeout()
            wait_set.wait(int(max(0.0, min(wake - now, timeout)) * 1e9))
            worked = False
            for handle, msg_type, callback in polled:   # the newest /clock only
                newest = None
                while (taken := handle.take_message(msg_type, True)) is not None:
                    newest = taken[0]
                if newest is not None:
                    callback(deserialize_message(newest, msg_type))
            if takes:
                ready = wait_set.get_ready_entities("subscription")
                for handle, pointer, msg_type, raw, callback, message_only in takes:
                    if pointer not in ready:
                        continue
                    while (taken := handle.take_message(msg_type, raw)) is not None:
                        worked = True
                        if message_only:
                            callback(taken[0])
                        else:
                            callback(*taken)
            for handle, callback in timer_handles:
                if handle.is_timer_ready():
                    handle.call_timer()
                    callback()
            if service_pointers:
                ready = wait_set.get_ready_entities("service")
                for service, pointer in service_pointers:
                    if pointer in ready:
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

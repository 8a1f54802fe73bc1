"""Compile every kernel (jit.py) once, or load it from numba's on-disk cache.

``python -m lwa4_posture_control.core.offline.warmup`` (``make venv`` runs it after installing; the
test suite's conftest, ``lwa4`` and the nodes at start-up call ``warm_up``). A first compile
takes tens of seconds; afterwards loading the cache takes about a second, so processes started
later (nodes, tests) do not pay the compile inside their first control cycle. The first
compile is announced (``COMPILE_NOTICE``, through the caller's ``announce``); a cached start
is silent. "Cached" is a marker written next to numba's cache after a complete warm-up, per
Python and numba version (the cache directory itself is keyed on the core sources). Exercises each path a run can take: both
compensations, a compiled and a numpy objective, speed scaling and joint-limit avoidance,
the simulator, the direction filter, ``maximize_pfl_speed``'s measure and the Python wrappers
of the kernels.
"""

from __future__ import annotations

import fcntl
from dataclasses import replace
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..numerics import jit


@contextmanager
def _one_process_at_a_time():
    """Serialise the compiling warm-ups of processes started together (``lwa4 demo``, a launch file):
    numba's cache is not safe against two processes compiling and saving the same kernel at
    once (seen here as a KeyError in ``numba.core.caching``, which killed a node). The first
    process compiles and saves; the others then load the cache. An advisory ``flock`` on a
    file next to the cache (the temp directory if there is none); without one, no lock."""
    path = Path(jit.cache_directory() or tempfile.gettempdir()) / "lwa4_warmup.lock"
    try:
        handle = open(path, "a")
    except OSError:
        yield
        return
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


COMPILE_NOTICE = "compiling control kernels once (~10–30 s) …"


def _marker() -> Path | None:
    """The file that says "warmed up" for these sources, this Python and this numba (None:
    not compiled, or numba's default cache location, where we cannot tell)."""
    if not jit.COMPILED:
        return None
    import numba
    directory = numba.config.CACHE_DIR or jit.cache_directory()   # NUMBA_CACHE_DIR wins
    if not directory:
        return None
    return Path(directory) / (f"warmed-py{sys.version_info[0]}{sys.version_info[1]}-"
                              f"numba{numba.__version__}")


def needs_compile() -> bool:
    """Whether a warm-up would compile (no complete cache of these sources yet)."""
    marker = _marker()
    return marker is not None and not marker.exists()


def warm_up(announce=None) -> float:
    """Run each kernel once (one process at a time); returns the seconds it took.

    ``announce(COMPILE_NOTICE)`` is called first when the kernels are not cached yet (e.g.
    ``print`` or a node's logger); nothing is announced when they are."""
    started = time.perf_counter()
    if _marker() is not None and not needs_compile():
        # complete cache: loading only reads it, so processes load side by side (4 at once on
        # the loaded 2-core VM: 4.3-8.6 s each, against 7.7-13.5 s in turns behind the lock)
        _run_each_kernel()
        return time.perf_counter() - started
    if announce is not None and needs_compile():
        announce(COMPILE_NOTICE)
    with _one_process_at_a_time():
        _run_each_kernel()
        marker = _marker()
        if marker is not None and not marker.exists():
            try:
                marker.touch()
            except OSError:
                pass
    return time.perf_counter() - started


def warm_up_if_needed(announce) -> bool:
    """For commands that use the kernels later anyway (``lwa4 experiment``, ``demo``,
    ``analyze``): compile now, announced, if they are not cached; else do nothing (they load
    lazily, in about a second). Returns whether it compiled."""
    if not needs_compile():
        return False
    warm_up(announce)
    return True


def _run_each_kernel() -> None:
    from ..control.controller import Gains, PostureController
    from .experiment import PAPER_Q0, preset, run_experiment
    from ..control.force_direction import ForceDirection
    from ..robot.limits import LimitSettings, joint_limit_avoidance, null_space_speed_scale
    from ..robot.model import ArmModel
    from ..numerics.pseudo_inverse import DampingSettings, damped_pseudo_inverse
    from ..control.pfl_speed import PflSpeedSubtask
    from ..safety.body_model import load_body_model
    from ..safety.contact import BodyPoints, ContactMonitor

    model = ArmModel()
    run_experiment(preset("default", duration=0.003), model)     # session, trajectory, simulator
    with_person = preset("default", duration=0.003, human=(0.0, -0.5, 0.6))   # contact monitor
    run_experiment(replace(with_person, controller=with_person.controller.with_changes(
        objective_point="contact")), model)
    run_experiment(replace(with_person, controller=with_person.controller.with_changes(
        speed_governor="iso_ts_15066", pfl_distance=2.0)), model)    # the governor's cycle
    q = np.array(PAPER_Q0)
    q[2] = model.limits.upper[2] - 0.05                            # inside the avoidance margin
    state = model.state(q, np.full(model.n, 0.5))
    x, zero = state.x + 0.01, np.zeros(3)
    for objective in ("maximize_force", "minimize_effective_mass"):
        controller = PostureController(model, objective, Gains(k=50.0), "paper",
                                       limits=LimitSettings(0.2, 0.3, 0.9))
        controller.compute_from_state(state, x, np.full(3, 0.3), zero, (1.0, 0.0, 0.0), zero)
    direction = ForceDirection()
    direction.offer_human((1.0, 0.0, 0.5), 0.0, state.x)
    direction.update(state.x, 0.001)
    pinv = damped_pseudo_inverse(state.J, DampingSettings())
    pinv.rate(state.Jdot)
    DampingSettings().damping_squared(0.01)
    state.hessian_contraction_with_rate(np.array([1.0, 0.0, 0.0]), zero)
    joint_limit_avoidance(q, state.qd, model.limits.lower, model.limits.upper, LimitSettings())
    null_space_speed_scale(np.ones(model.n), np.ones(model.n), model.limits.velocity, 0.9)
    # maximize_pfl_speed's kernels (pfl_speed.py): a face beside the tip, the path moving
    monitor = ContactMonitor(model, load_body_model())
    face = BodyPoints([state.x + np.array([0.0, 0.2, 0.0])], [0.08], ("face",))
    PflSpeedSubtask(monitor, 0.8, 2.0).subtask(state, face, 0.0, np.array([0.0, 0.2, 0.0]), 1.0)


def main() -> None:
    seconds = warm_up(announce=lambda line: print(line, flush=True))
    state = "compiled" if jit.COMPILED else "numba not available: plain Python"
    print(f"lwa4_posture_control kernels ready ({state}) in {seconds:.1f} s")


if __name__ == "__main__":
    main()

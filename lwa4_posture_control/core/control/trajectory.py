"""Desired tip trajectories x_d(t), ẋ_d(t), ẍ_d(t) in the base frame [m, m/s, m/s²].

- ``ClosedCurve``: the paper-like smooth closed 3-D curve (docs/design.md "The paper experiment"): it starts and ends
  at rest at the start point, with the curve parameter θ = 2π s(t) driven by a quintic
  time scaling s(t) (velocity and acceleration zero at both ends).
- ``ConstantSetpoint``: hold one point.
- ``Waypoints``: rest-to-rest quintic (minimum-jerk) segments through user waypoints.

``quintic_time_scaling`` and ``closed_curve_sample`` are kernels (jit.py): the closed curve
is sampled every control cycle.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..numerics.jit import jit
from ..robot.model import as_vector


@jit
def quintic_time_scaling(tau):
    """s, ds/dτ, d²s/dτ² of s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (held outside)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
    ds = 30.0 * t2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


class Trajectory(ABC):
    """x_d(t) with its first two time derivatives."""

    duration: float

    @abstractmethod
    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d [m], ẋ_d [m/s], ẍ_d [m/s²]) at time t [s]."""


@dataclass
class ConstantSetpoint(Trajectory):
    """Hold ``point`` [m]."""

    point: np.ndarray
    duration: float = float("inf")

    def __post_init__(self):
        self.point = as_vector(self.point, 3, "setpoint")

    def sample(self, t):
        return self.point.copy(), np.zeros(3), np.zeros(3)


@dataclass
class ClosedCurve(Trajectory):
    """x_d(θ) = start + [a_x(1 − cos θ), a_y sin θ, a_z(1 − cos 2θ)], θ = 2π s(t/T).

    Args:
        start: start (and end) point [m], normally the tip position of q0.
        amplitudes: (a_x, a_y, a_z) [m].
        duration: T [s].
    """

    start: np.ndarray
    amplitudes: np.ndarray
    duration: float = 20.0

    def __post_init__(self):
        self.start = np.array(as_vector(self.start, 3, "trajectory start"))
        self.amplitudes = np.array(as_vector(self.amplitudes, 3, "trajectory amplitudes"))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InvalidInput(f"trajectory duration must be > 0 s, got {self.duration}")

    def sample(self, t):
        values = np.empty(9)
        closed_curve_sample(float(t), self.start, self.amplitudes, float(self.duration), values)
        return values[0:3], values[3:6], values[6:9]


@jit
def closed_curve_sample(t, start, amplitudes, duration, out):
    """out = (x_d, ẋ_d, ẍ_d) of ``ClosedCurve`` at time t [s]: with θ(t), the shape's first and
    second θ-derivatives d1, d2: ẋ_d = d1 θ̇ and ẍ_d = d2 θ̇² + d1 θ̈."""
    s, ds, dds = quintic_time_scaling(t / duration)
    th = 2.0 * math.pi * s
    th_d = 2.0 * math.pi * ds / duration
    th_dd = 2.0 * math.pi * dds / duration ** 2
    ax, ay, az = amplitudes[0], amplitudes[1], amplitudes[2]
    c, sn, c2, s2 = math.cos(th), math.sin(th), math.cos(2 * th), math.sin(2 * th)
    shape = (ax * (1 - c), ay * sn, az * (1 - c2))
    d1 = (ax * sn, ay * c, 2 * az * s2)           # d/dθ
    d2 = (ax * c, -ay * sn, 4 * az * c2)          # d²/dθ²
    for i in range(3):
        out[i] = start[i] + shape[i]
        out[3 + i] = d1[i] * th_d
        out[6 + i] = d2[i] * th_d ** 2 + d1[i] * th_dd


@dataclass
class Waypoints(Trajectory):
    """Rest-to-rest quintic segments through ``points`` (k×3 [m]) reached at ``times`` (k, [s],
    strictly increasing, the first normally 0). Holds the first point before and the last after."""

    points: np.ndarray
    times: np.ndarray

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float)
        times = np.asarray(self.times, dtype=float).reshape(-1)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 1:
            raise InvalidInput(f"waypoints must be a k×3 array, got shape {pts.shape}")
        if times.shape != (pts.shape[0],):
            raise InvalidInput(f"need one time per waypoint: {pts.shape[0]} points, {times.size} times")
        if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(times))):
            raise InvalidInput("waypoints and times must be finite")
        if np.any(np.diff(times) <= 0):
            raise InvalidInput(f"waypoint times must be strictly increasing, got {times.tolist()}")
        self.points, self.times = pts, times
        self.duration = float(times[-1])

    def sample(self, t):
        pts, times = self.points, self.times
        if t <= times[0]:
            return pts[0].copy(), np.zeros(3), np.zeros(3)
        if t >= times[-1]:
            return pts[-1].copy(), np.zeros(3), np.zeros(3)
        i = int(np.searchsorted(times, t, side="right")) - 1
        T = times[i + 1] - times[i]
        s, ds, dds = quintic_time_scaling((t - times[i]) / T)
        delta = pts[i + 1] - pts[i]
        return pts[i] + s * delta, delta * ds / T, delta * dds / T ** 2


TRAJECTORY_TYPES = ("closed_curve", "setpoint", "waypoints")


def make_trajectory(kind: str, start, *, amplitudes=(0.08, 0.08, -0.04), duration=20.0,
                    setpoint=None, waypoints=None, waypoint_times=None) -> Trajectory:
    """Build a trajectory from configuration values.

    Args:
        kind: one of ``TRAJECTORY_TYPES``.
        start: the tip position at the start [m] (the curve's start; the default setpoint).
        amplitudes, duration: ``ClosedCurve`` parameters.
        setpoint: point [m] for ``setpoint`` (default: ``start``).
        waypoints: flat list of 3·k numbers or k×3 [m]; ``waypoint_times`` (k values [s]).
            ``start`` is prepended at t = 0 when the first time is > 0.
    """
    if kind == "closed_curve":
        return ClosedCurve(start, amplitudes, duration)
    if kind == "setpoint":
        return ConstantSetpoint(start if setpoint is None or len(setpoint) == 0 else setpoint)
    if kind == "waypoints":
        pts = np.asarray(waypoints if waypoints is not None else [], dtype=float)
        if pts.size == 0 or pts.size % 3:
            raise InvalidInput("waypoints need 3·k numbers (x, y, z per point)")
        pts = pts.reshape(-1, 3)
        times = np.asarray(waypoint_times if waypoint_times is not None else [], dtype=float)
        if times.size == pts.shape[0] and times[0] > 0:
            pts = np.vstack((as_vector(start, 3, "trajectory start"), pts))
            times = np.concatenate(([0.0], times))
        return Waypoints(pts, times)
    raise InvalidInput(f"unknown trajectory type {kind!r}; accepted: {', '.join(TRAJECTORY_TYPES)}")

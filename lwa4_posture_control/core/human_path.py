"""Where the simulated person is: a fixed point or a closed walk around the arm (ROS-free).

Walk: the person walks an ellipse in the horizontal plane at chest height ``height`` [m],

    e(t) = [c_x + r_x cos θ, c_y + r_y sin θ, height],   θ = 2π t/T + θ_0,

and, optionally, once per lap steps toward an ``approach_point`` (e.g. the arm's tip) so that
at the approach phase θ_a the distance to it is exactly ``approach_distance`` [m]:

    p(t) = e(t) + w(θ) f (a − e(t)),   w(θ) = ((1 + cos(θ − θ_a))/2)^8,
    f = max(0, 1 − d/‖a − e(θ_a)‖).

Every term is 2π-periodic and smooth in θ, so the path is closed (p(t + T) = p(t)) with a
continuous velocity; w is ≈ 0 away from θ_a, so the rest of the lap is the plain ellipse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from .model import as_vector

APPROACH_SHARPNESS = 8      # exponent of the approach bump w(θ)


@dataclass(frozen=True)
class FixedPosition:
    """The person stands at ``position`` [m] (base frame)."""

    position: tuple

    def __post_init__(self):
        object.__setattr__(self, "position", tuple(as_vector(self.position, 3, "position").tolist()))

    def at(self, t: float) -> np.ndarray:
        return np.array(self.position)


@dataclass(frozen=True)
class EllipseWalk:
    """A closed walk (module docstring). Units: m, s; ``phase`` θ_0 and ``approach_phase`` θ_a
    as fractions of a lap (0..1); ``approach_point`` None for the plain ellipse."""

    center: tuple = (0.0, 0.0)
    radii: tuple = (1.2, 1.0)
    height: float = 0.9
    period: float = 20.0
    phase: float = 0.0
    approach_point: tuple | None = None
    approach_distance: float = 0.3
    approach_phase: float = 0.5

    def __post_init__(self):
        object.__setattr__(self, "center", tuple(as_vector(self.center, 2, "center").tolist()))
        radii = as_vector(self.radii, 2, "radii")
        if np.any(radii <= 0):
            raise InvalidInput(f"radii must be > 0 m, got {radii.tolist()}")
        object.__setattr__(self, "radii", tuple(radii.tolist()))
        for name in ("height", "phase", "approach_phase"):
            if not math.isfinite(getattr(self, name)):
                raise InvalidInput(f"{name} must be finite, got {getattr(self, name)}")
        if not (math.isfinite(self.period) and self.period > 0):
            raise InvalidInput(f"period must be > 0 s, got {self.period}")
        if self.approach_point is not None:
            point = as_vector(self.approach_point, 3, "approach_point")
            object.__setattr__(self, "approach_point", tuple(point.tolist()))
            if not (math.isfinite(self.approach_distance) and self.approach_distance > 0):
                raise InvalidInput(f"approach_distance must be > 0 m, got {self.approach_distance}")

    def _ellipse(self, theta: float) -> np.ndarray:
        (cx, cy), (rx, ry) = self.center, self.radii
        return np.array([cx + rx * math.cos(theta), cy + ry * math.sin(theta), self.height])

    def at(self, t: float) -> np.ndarray:
        """Position [m] at time t [s]."""
        theta = 2.0 * math.pi * (t / self.period + self.phase)
        p = self._ellipse(theta)
        if self.approach_point is None:
            return p
        a = np.array(self.approach_point)
        theta_a = 2.0 * math.pi * self.approach_phase
        gap = float(np.linalg.norm(a - self._ellipse(theta_a)))
        fraction = max(0.0, 1.0 - self.approach_distance / gap) if gap > 0 else 0.0
        weight = (0.5 * (1.0 + math.cos(theta - theta_a))) ** APPROACH_SHARPNESS
        return p + weight * fraction * (a - p)

    def closest_approach_time(self) -> float:
        """A time [s] in [0, T) at which the approach happens (θ = θ_a)."""
        return ((self.approach_phase - self.phase) % 1.0) * self.period

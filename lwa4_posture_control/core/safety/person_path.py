"""Where the simulated person is: a fixed point or a closed walk around the arm (ROS-free).

Walk: the person walks an ellipse in the horizontal plane at chest height ``height`` [m],

    e(t) = [c_x + r_x cos θ, c_y + r_y sin θ, height],   θ = 2π t/T + θ_0,

and, optionally, once per lap steps toward an ``approach_point`` (e.g. the arm's tip) so that
at the approach phase θ_a the distance to it is exactly ``approach_distance`` [m]:

    p(t) = e(t) + w(θ) f (a − e(t)),   w(θ) = ((1 + cos(θ − θ_a))/2)^8,
    f = max(0, 1 − d/‖a − e(θ_a)‖).

Every term is 2π-periodic and smooth in θ, so the path is closed (p(t + T) = p(t)) with a
continuous velocity; w is ≈ 0 away from θ_a, so the rest of the lap is the plain ellipse.

Body points (``WalkingPerson``): the walking point p(t) above is the person's chest; around it
a few spheres for /human/body_points, in this order (``BODY_POINT_NAMES``, regions
``BODY_POINT_REGIONS`` of the body model, docs/contact-safety.md, radii ``BODY_POINT_RADII``):

    0 head        p + [0, 0, 0.40]                          skull_forehead, 0.10 m
    1 chest       p                                         chest,          0.15 m
    2 left hand   p + 0.22 l − [0, 0, 0.45]  (hanging)      hands_fingers,  0.05 m
    3 right hand  h_r(t) (below)                            hands_fingers,  0.05 m

with the facing direction f = horizontal unit vector from p toward the ellipse centre (the
arm; +x if p is on the centre's vertical) and l = z × f (the person's left). The right hand
hangs at p − 0.22 l − [0, 0, 0.45] and, during the approach, reaches toward the approach
point a from the right shoulder s = p − 0.20 l + [0, 0, 0.15]:

    h_r(t) = h_rest(t) + w(θ) (s + L (a − s)/‖a − s‖ − h_rest(t)),
    L = min(ARM_LENGTH, max(0, ‖a − s‖ − reach_distance)),

so at the approach the hand's centre is ``reach_distance`` short of a (or at arm's length).
The offsets are plausible adult proportions relative to the chest (head centre ~0.4 m above
the chest, hands hanging ~0.45 m below it, shoulders ~0.2 m to each side; ARM_LENGTH 0.65 m),
not anthropometric data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..robot.model import as_vector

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
        weight = self._weight(theta, theta_a)
        return p + weight * fraction * (a - p)

    @staticmethod
    def _weight(theta: float, theta_a: float) -> float:
        return (0.5 * (1.0 + math.cos(theta - theta_a))) ** APPROACH_SHARPNESS

    def approach_weight(self, t: float) -> float:
        """w(θ(t)) ∈ [0, 1]: 1 at the approach, ≈ 0 away from it (0 without approach_point)."""
        if self.approach_point is None:
            return 0.0
        theta = 2.0 * math.pi * (t / self.period + self.phase)
        return self._weight(theta, 2.0 * math.pi * self.approach_phase)

    def closest_approach_time(self) -> float:
        """A time [s] in [0, T) at which the approach happens (θ = θ_a)."""
        return ((self.approach_phase - self.phase) % 1.0) * self.period


# --------------------------------------------------------------------------- body points

BODY_POINT_NAMES = ("head", "chest", "left_hand", "right_hand")
BODY_POINT_REGIONS = ("skull_forehead", "chest", "hands_fingers", "hands_fingers")
BODY_POINT_RADII = (0.10, 0.15, 0.05, 0.05)     # m
HEAD_ABOVE_CHEST = 0.40        # m
HAND_BELOW_CHEST = 0.45        # m, hanging hands
HAND_SIDE = 0.22               # m, hands beside the body
SHOULDER_ABOVE_CHEST = 0.15    # m
SHOULDER_SIDE = 0.20           # m
ARM_LENGTH = 0.65              # m, shoulder to hand centre
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class WalkingPerson:
    """The body points of a person whose chest follows ``path`` (an ``EllipseWalk`` or a
    ``FixedPosition``; module docstring). ``reach_distance`` [m]: how far short of the approach
    point the reaching hand's centre stops. ``at(t)`` → (4, 3) array [m], base frame, in
    ``BODY_POINT_NAMES`` order."""

    path: object
    reach_distance: float = 0.15

    def __post_init__(self):
        if not (math.isfinite(self.reach_distance) and self.reach_distance >= 0):
            raise InvalidInput(f"reach_distance must be >= 0 m, got {self.reach_distance}")

    def _facing(self, chest: np.ndarray) -> np.ndarray:
        center = np.asarray(getattr(self.path, "center", (0.0, 0.0)), dtype=float)
        f = np.array([center[0] - chest[0], center[1] - chest[1], 0.0])
        norm = float(np.linalg.norm(f))
        return f / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])

    def at(self, t: float) -> np.ndarray:
        chest = self.path.at(t)
        left = np.cross(_UP, self._facing(chest))
        points = np.empty((len(BODY_POINT_NAMES), 3))
        points[0] = chest + HEAD_ABOVE_CHEST * _UP
        points[1] = chest
        points[2] = chest + HAND_SIDE * left - HAND_BELOW_CHEST * _UP
        rest = chest - HAND_SIDE * left - HAND_BELOW_CHEST * _UP
        weight = self.path.approach_weight(t) if hasattr(self.path, "approach_weight") else 0.0
        if weight > 0.0:
            a = np.array(self.path.approach_point)
            shoulder = chest - SHOULDER_SIDE * left + SHOULDER_ABOVE_CHEST * _UP
            delta = a - shoulder
            gap = float(np.linalg.norm(delta))
            if gap > 0.0:
                reach = min(ARM_LENGTH, max(0.0, gap - self.reach_distance))
                rest = rest + weight * (shoulder + reach * delta / gap - rest)
        points[3] = rest
        return points

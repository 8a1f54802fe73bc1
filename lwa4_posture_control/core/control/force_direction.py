"""The force direction u toward the person, updated live (docs/design.md "Mathematics").

u = (p_person − x)/‖p_person − x‖, with these rules (docs/faults.md):

- a human position that is not finite (or absurd, a coordinate beyond 1 km), or closer
  than ``min_distance`` to the tip, is
  ignored and the last valid target direction is kept (u is undefined at the tip);
- when no valid human position has arrived for ``human_timeout`` seconds (or none ever did)
  the target falls back to ``default_direction``;
- u follows its target through a first-order filter on the unit sphere with time constant
  ``time_constant`` [s], so u̇ = (I − uuᵀ)(u_target − u)/T stays bounded by 2/T and so does
  ġ. With T = 0 u jumps to its target and u̇ = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from .controller import unit_direction
from ..numerics.jit import jit

MAX_PERSON_COORDINATE = 1e3   # m; larger coordinates are treated as broken measurements

HUMAN = "human"          # u points at a recent valid human position
DEFAULT = "default"      # no recent human position: default_direction


@dataclass
class PersonCheck:
    """Outcome of offering one human position: ``accepted`` or the reason it was not."""

    accepted: bool
    reason: str = ""


class ForceDirection:
    """Tracks u from human positions [m] and tip positions [m] (base frame), times in s."""

    def __init__(self, default_direction=(1.0, 0.0, 0.0), human_timeout: float = 0.5,
                 min_distance: float = 0.05, time_constant: float = 0.1):
        if not (math.isfinite(human_timeout) and human_timeout > 0):
            raise InvalidInput(f"human_timeout must be > 0 s, got {human_timeout}")
        if not (math.isfinite(min_distance) and min_distance >= 0):
            raise InvalidInput(f"min_human_distance must be >= 0 m, got {min_distance}")
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise InvalidInput(f"direction_time_constant must be >= 0 s, got {time_constant}")
        self.default_direction = unit_direction(default_direction)
        self.human_timeout = float(human_timeout)
        self.min_distance = float(min_distance)
        self.time_constant = float(time_constant)
        self.u = self.default_direction.copy()
        self.u_rate = np.zeros(3)
        self.source = DEFAULT
        self._human = None          # latest valid human position
        self._person_time = -math.inf
        self._target = self.default_direction.copy()
        self._time = None
        self.rejected = {"not_finite": 0, "too_close": 0}

    def set_default_direction(self, direction) -> None:
        self.default_direction = unit_direction(direction)

    def offer_human(self, position, time: float, tip) -> PersonCheck:
        """Offer a human position measured at ``time`` [s] given the current tip position."""
        p = np.asarray(position, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or np.any(np.abs(p) > MAX_PERSON_COORDINATE):
            self.rejected["not_finite"] += 1
            return PersonCheck(False, "human position is not finite (or beyond "
                                     f"{MAX_PERSON_COORDINATE:g} m)")
        distance = float(np.linalg.norm(p - np.asarray(tip, dtype=float)))
        if distance < max(self.min_distance, 1e-9):
            self.rejected["too_close"] += 1
            return PersonCheck(False, f"human is {distance:.3f} m from the tip, closer than "
                                     f"min_human_distance {self.min_distance} m")
        self._human, self._person_time = p, float(time)
        return PersonCheck(True)

    def update(self, tip, time: float):
        """Advance the filter to ``time`` [s] for tip position ``tip`` [m]: returns (u, u̇)."""
        if self._human is not None and time - self._person_time <= self.human_timeout:
            delta = self._human - np.asarray(tip, dtype=float)
            distance = float(np.linalg.norm(delta))
            if distance >= max(self.min_distance, 1e-9):
                self._target = delta / distance   # else: keep the last valid target
            self.source = HUMAN
        else:
            self._target = self.default_direction
            self.source = DEFAULT
        dt = 0.0 if self._time is None else max(time - self._time, 0.0)
        self._time = float(time)
        if self.time_constant == 0.0:
            self.u, self.u_rate = self._target.copy(), np.zeros(3)
            return self.u, self.u_rate
        alpha = 1.0 - math.exp(-dt / self.time_constant)
        filtered = np.empty((2, 3))
        filter_direction(self.u, self._target, alpha, self.time_constant, filtered)
        self.u, self.u_rate = filtered[0], filtered[1]
        return self.u, self.u_rate


@jit
def filter_direction(u, target, alpha, time_constant, out):
    """One step of the first-order filter on the unit sphere: out[0] = the new u, the
    normalised blend u + α(u_target − u) (through a perpendicular direction when the target
    is exactly opposite), out[1] = u̇ = (I − uuᵀ)(u_target − u)/T at the new u."""
    blended = u + alpha * (target - u)
    norm = math.sqrt(blended[0] ** 2 + blended[1] ** 2 + blended[2] ** 2)
    if norm > 1e-9:
        new = blended / norm
    else:  # exactly opposite target: turn through any perpendicular direction
        axis = np.array((0.0, 0.0, 1.0)) if abs(u[2]) < 0.9 else np.array((1.0, 0.0, 0.0))
        new = np.array((u[1] * axis[2] - u[2] * axis[1], u[2] * axis[0] - u[0] * axis[2],
                        u[0] * axis[1] - u[1] * axis[0]))
        new = new / math.sqrt(new[0] ** 2 + new[1] ** 2 + new[2] ** 2)
    error = target - new
    along = new[0] * error[0] + new[1] * error[1] + new[2] * error[2]
    for c in range(3):
        out[0, c] = new[c]
        out[1, c] = (error[c] - new[c] * along) / time_constant

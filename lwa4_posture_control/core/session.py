"""One controlled run: the per-cycle sequence the node and the offline runner share.

For each state (q [rad], q̇ [rad/s]) at time t [s]: the snapshot is evaluated once; on the
first state — or when t goes back (the simulator restarted) — the trajectory is anchored at
the current tip (trajectory time t − t_start) and the force direction filter restarts; a
human position offered with the state updates u (``force_direction.py``); then eq. (2)–(4)
(``controller.py``). Running the same sequence in both places is what makes lockstep runs
over DDS equal the offline experiment bit for bit.

Optionally (``trajectory_hold_error`` > 0; off by default) the trajectory waits for the
arm: while the tip error exceeds it (e.g. after the brakes held the arm, or while torques
saturate), trajectory time stops and x_d is held at rest (ẋ_d = ẍ_d = 0); it runs on once
the error is below half that value. A resumed arm then catches up at most that distance
instead of the whole way the trajectory moved on meanwhile. It is off by default because a
trajectory that leaves the workspace would wait at its edge for ever. In normal tracking
(errors of µm) it never engages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ControllerConfig
from .controller import ControlOutput, PostureController
from .force_direction import ForceDirection, HumanCheck
from .model import ArmModel, ArmState


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


@dataclass
class Step:
    """Result of one ``ControlSession.step``."""

    state: ArmState
    output: ControlOutput
    restarted: bool                 # the trajectory was (re-)anchored at this state
    human: HumanCheck | None        # outcome of the offered human position, if any


class ControlSession:
    """Trajectory, force direction and controller of one run.

    Args:
        model: the arm model.
        config: controller settings (trajectory, gains, direction rules); ``config`` may be
            replaced between steps (runtime parameters): new episodes use the new one.
        controller: the controller to use (default: built from ``config``).
    """

    def __init__(self, model: ArmModel, config: ControllerConfig,
                 controller: PostureController | None = None):
        self.model = model
        self.config = config
        self.controller = controller or config.make_controller(model)
        self.direction = self._new_direction()
        self.trajectory = None
        self.t_start = None
        self.last_time = None
        self.episode = 0                # incremented whenever the trajectory is (re-)anchored
        self.held_time = 0.0            # s of trajectory time skipped while holding
        self.holding = False

    def _new_direction(self) -> ForceDirection:
        c = self.config
        return ForceDirection(c.default_direction, c.human_timeout, c.min_human_distance,
                              c.direction_time_constant)

    def step(self, q, qd, t: float, human=None) -> Step:
        """One control cycle for the state at time t [s], with an optional new human
        position [m] (base frame). Raises ``InvalidInput`` for a malformed state."""
        state = self.model.state(q, qd)
        restarted = self.last_time is None or t < self.last_time
        if restarted:
            self.trajectory = self.config.make_trajectory(state.x)
            self.t_start = t
            self.direction = self._new_direction()
            self.episode += 1
            self.held_time, self.holding = 0.0, False
        elif self.holding:
            self.held_time += t - self.last_time
        self.last_time = t
        check = None if human is None else self.direction.offer_human(human, t, state.x)
        u, u_rate = self.direction.update(state.x, t)
        x_d, xd_d, xdd_d = self.trajectory.sample(t - self.t_start - self.held_time)
        hold = self.config.trajectory_hold_error
        if hold > 0.0:
            error = float(np.linalg.norm(x_d - state.x))
            self.holding = error > hold or (self.holding and error > 0.5 * hold)
            if self.holding:
                xd_d, xdd_d = _ZERO3, _ZERO3
        out = self.controller.compute_from_state(state, x_d, xd_d, xdd_d, u, u_rate)
        return Step(state, out, restarted, check)

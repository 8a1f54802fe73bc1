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

Contact safety (docs/contact-safety.md): ``step(…, human=…, body_points=…)`` also feeds
the person input (``person.py``: validated, stale after ``human_timeout``); while a fresh
person is known the contact monitor (``contact.py``) gives ``Step.contact`` (else None) and
``Step.person`` says ``none`` / ``fresh`` / ``stale``. A ``human`` point is one body point of
``human_radius`` in ``human_body_region``; it also steers u exactly as before. With
``objective_point: contact`` the sub-task is the objective at the contact point
(``contact_objective.py``, blended over switches of the closest pair); with ``tip`` (the
default) the torques are bit for bit those without the monitor. The monitor carries this
controller's gains: within ``pfl_distance`` its permissible speed is the controller-aware one
(``controlled_contact.py``: v_max/κ, κ ≥ 1, with the motion terms of the commanded ẍ_d:
the second difference of the last three x_d, ``contact_motion.push_command``), which the
governor then keeps to. ``maximize_pfl_speed``
(pfl_speed.py) acts at every near pair whatever ``objective_point`` says: the session gives it
the cycle's person and the path's x′ (ẋ_d at σ = 1).

Speed governor (``speed_governor: iso_ts_15066``; ``governor.py``): the trajectory is sampled
at its own time τ = t − t_start − held − ∫(1 − σ)dt, and x_d, ẋ_d = σx′, ẍ_d = σ²x″ + σ̇x′
are commanded; the self-motion's g (the objective's, at the tip or at the contact point) is
scaled by s with ġ ← sġ + ṡg. Its constraints are the closest pair, the next closest links and
the closest pair of every other body point within pfl_distance (``_governor_constraints``).
``Step.governor`` reports σ, τ and the prediction. With
``off`` (the default) none of this runs: the torques are bit for bit those without it, and
``Step.speed_scaling`` = 1, ``Step.path_time`` = t − t_start − held.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..safety.body_model import load_body_model
from .config import ControllerConfig
from ..safety.contact import Contact, ContactMonitor
from ..safety.controlled_contact import ControlledPrediction
from .contact_objective import ContactSubtask
from .pfl_speed import PflSpeedSubtask
from .controller import ControlOutput, PostureController, unit_direction
from .force_direction import ForceDirection, PersonCheck
from ..safety.constraint_rows import ConstraintRows, may_bind
from ..safety.contact_motion import push_command
from ..safety.governor import C_PARTNER, ConstraintTable, GovernorState, SpeedGovernor, entry_time
from ..robot.model import ArmModel, ArmState
from .objectives import FORCE_MEASURE
from ..safety.person import NO_PERSON, PersonInput


_ZERO3 = np.zeros(3)
#: other body points whose closest pair the governor re-evaluates per cycle (``_governor_constraints``)
OTHER_BODIES_PER_CYCLE = 2
_ZERO3.flags.writeable = False


@dataclass
class Step:
    """Result of one ``ControlSession.step``."""

    state: ArmState
    output: ControlOutput
    restarted: bool                 # the trajectory was (re-)anchored at this state
    human: PersonCheck | None        # outcome of the offered human position, if any
    contact: Contact | None = None  # closest pair arm ↔ person; None while no fresh person
    person: str = NO_PERSON         # person.NO_PERSON | PERSON_FRESH | PERSON_STALE
    body_points: PersonCheck | None = None   # outcome of the offered body points, if any
    speed_scaling: float = 1.0      # σ of the speed governor (1 without it)
    path_time: float = 0.0          # τ [s], the trajectory's own time
    governor: GovernorState | None = None   # the governor's cycle (None while it is off)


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
        self._last_state = None             # the last step's ArmState (offer_person's tip)
        self.episode = 0                # incremented whenever the trajectory is (re-)anchored
        self.held_time = 0.0            # s of trajectory time skipped while holding
        self.holding = False
        self.body_model = load_body_model(config.body_model_file)
        self.contact_monitor = self._new_contact_monitor()
        self.person = self._new_person()
        self.contact_subtask = self._new_contact_subtask()
        self.pfl_subtask = PflSpeedSubtask(self.contact_monitor, config.safety_factor,
                                           config.pfl_distance)
        self._cycle_points = None          # the fresh person's body points of this cycle
        self._contact_config = config
        self.governor = SpeedGovernor(config.governor)
        self._governor_config = config
        self._governor_cycle = 0           # governed cycles with a near person (neighbour turns)
        self._neighbour_constraints = {}   # side (0, 1: next closest links) -> (key, cycle, within)
        self._constraint_table = None      # the governor's rows (``_governor_constraints``)
        self._joint_speed_limit = None     # (q̇_max, speed_limit_fraction) the governor caps σ, s to
        self._constraint_rows = None       # their packing (constraint_rows.py)
        self._body_constraints = {}        # body index -> (cycle refreshed, may bind)
        self._margin_time = 0.0            # governor's entry_time + dt of this cycle [s]
        # the last three commanded x_d [m] and their times [s]: the monitor's ẍ_d (push_command)
        self._command_positions, self._command_times, self._commands = np.zeros((3, 3)), np.zeros(3), 0

    def _new_contact_monitor(self) -> ContactMonitor:
        """The monitor with the controller-aware prediction of this controller's gains within
        pfl_distance (``controlled_contact.py``)."""
        controlled = ControlledPrediction.of(self.controller.gains, self.config.pfl_distance)
        return ContactMonitor(self.model, self.body_model, controlled)

    def _new_direction(self) -> ForceDirection:
        c = self.config
        return ForceDirection(c.default_direction, c.human_timeout, c.min_human_distance,
                              c.direction_time_constant)

    def _new_person(self) -> PersonInput:
        c = self.config
        return PersonInput(c.human_timeout, c.human_body_region, c.human_radius,
                           c.body_point_regions, c.body_point_radii, self.body_model.names)

    def _new_contact_subtask(self) -> ContactSubtask:
        return ContactSubtask(self.controller.objective, self.controller.gains.k,
                              self.config.contact_blend_time, self.contact_monitor)

    def _apply_contact_config(self) -> None:
        """Runtime parameters of the contact monitor take effect at once. The person's inputs,
        and whether one was ever seen, are kept: a parameter change must not look like no
        person (which could make the arm faster)."""
        c = self.config
        if (c.body_model_file != self._contact_config.body_model_file
                or c.pfl_distance != self._contact_config.pfl_distance):
            self.body_model = load_body_model(c.body_model_file)
            self.contact_monitor = self._new_contact_monitor()
            self.contact_subtask.monitor = self.contact_monitor
            self.pfl_subtask.monitor = self.contact_monitor
        else:
            # the controller-aware prediction follows the gains too (a higher K_p or K_v pushes
            # harder: a stale one would understate the force); a new monitor has them already
            self.contact_monitor.controlled = ControlledPrediction.of(self.controller.gains,
                                                                      c.pfl_distance)
        self.pfl_subtask.configure(c.safety_factor, c.pfl_distance)
        self.person.configure(c.human_timeout, c.human_body_region, c.human_radius,
                              c.body_point_regions, c.body_point_radii, self.body_model.names)
        self.contact_subtask.blend_time = c.contact_blend_time
        self._contact_config = c

    def step(self, q, qd, t: float, human=None, body_points=None) -> Step:
        """One control cycle for the state at time t [s], with an optional new human
        position [m] and new body points ((N, 3) [m] or a ``BodyPoints``), base frame.
        Raises ``InvalidInput`` for a malformed state; bad person input is reported in
        ``Step.human`` / ``Step.body_points`` and ignored."""
        state = self.model.state(q, qd)
        restarted = self.last_time is None or t < self.last_time
        if restarted:
            self.trajectory = self.config.make_trajectory(state.x)
            self.t_start = t
            self.direction = self._new_direction()
            self.episode += 1
            self.held_time, self.holding = 0.0, False
            self.person = self._new_person()
            self.contact_subtask = self._new_contact_subtask()
            self.pfl_subtask.reset()
            self.governor.restart()
            self._commands = 0
        elif self.holding:
            self.held_time += t - self.last_time
        if self.config is not self._contact_config:   # runtime parameters changed
            self._apply_contact_config()
        self.last_time, self._last_state = t, state
        check, points_check = self._offer_inputs(human, body_points, t, state.x)
        person_points, person = self.person.current(t)
        governed = self.config.speed_governor != "off"
        path_time, x_d, xd_d, xdd_d, dt = (self._governed_reference(t, state) if governed
                                           else self._reference(t, state))
        self._commands = push_command(self._command_positions, self._command_times,
                                      self._commands, x_d, t, self.contact_monitor.tip_acceleration)
        contact = None if person_points is None else self.contact_monitor.evaluate(state, person_points)
        self._cycle_points = person_points
        u, u_rate = self.direction.update(state.x, t)
        if governed:
            return self._governed_step(state, t, u, u_rate, restarted, check, contact, person,
                                       points_check, path_time, x_d, xd_d, xdd_d, dt)
        subtask = self._contact_point_subtask(state, contact, t, xd_d)
        out = self.controller.compute_from_state(state, x_d, xd_d, xdd_d, u, u_rate, subtask)
        return Step(state, out, restarted, check, contact, person, points_check, 1.0, path_time)

    def offer_person(self, human=None, body_points=None):
        """The person inputs of ``step``, offered between two cycles instead (a node calls this
        in the gap after a control callback, so that the next cycle does not pay for them): the
        same checks as in ``step``, at the last step's time and against its tip, and the contact
        monitor places the new spheres now; the next ``step`` without new inputs then only
        evaluates. Returns (human check, body points check) as ``Step.human`` and
        ``Step.body_points`` (None where nothing was offered), or None before the first step
        (no time and tip yet: offer them to ``step``)."""
        if self._last_state is None:
            return None
        t = self.last_time
        checks = self._offer_inputs(human, body_points, t, self._last_state.x)
        person_points, _ = self.person.current(t)
        if person_points is not None:
            self.contact_monitor.place_person(person_points)
        return checks

    def _offer_inputs(self, human, body_points, t: float, tip):
        """The new person inputs offered at time t [s] with the tip at ``tip`` [m]: (human
        check, body points check), None where nothing was offered."""
        check = None if human is None else self.direction.offer_human(human, t, tip)
        points_check = None if body_points is None else self.person.offer_body_points(body_points, t)
        if human is not None:
            self.person.offer_point(human, t)
        return check, points_check

    def _reference(self, t: float, state):
        """(τ [s], x_d [m], ẋ_d [m/s], ẍ_d [m/s²], dt = 0) of an ungoverned cycle at t [s]."""
        path_time = t - self.t_start - self.held_time
        x_d, xd_d, xdd_d = self.trajectory.sample(path_time)
        if self._update_hold(x_d, state):
            xd_d, xdd_d = _ZERO3, _ZERO3
        return path_time, x_d, xd_d, xdd_d, 0.0

    def _governed_reference(self, t: float, state):
        """(τ [s], x_d [m], x′ [m/s], x″ [m/s²], dt [s]) of a governed cycle at t [s]: the
        governor's time advanced to t (``SpeedGovernor.advance``), the path sampled at τ."""
        governor = self.governor
        if self._governor_config is not self.config:    # runtime parameters changed
            governor.settings, self._governor_config = self.config.governor, self.config
        dt = governor.advance(t, moving=not self.holding)
        self._margin_time = entry_time(governor.path.rate_limit, governor.path.acceleration_limit) + dt
        path_time = t - self.t_start - self.held_time - governor.lag
        x_d, x_prime, x_second = self.trajectory.sample(path_time)
        if self._update_hold(x_d, state):
            x_prime, x_second = _ZERO3, _ZERO3
        return path_time, x_d, x_prime, x_second, dt

    def _update_hold(self, x_d, state) -> bool:
        """Whether the trajectory waits this cycle (``trajectory_hold_error``, module doc)."""
        hold = self.config.trajectory_hold_error
        if hold > 0.0:
            error = float(np.linalg.norm(x_d - state.x))
            self.holding = error > hold or (self.holding and error > 0.5 * hold)
            return self.holding
        return False

    def _contact_point_subtask(self, state, contact, t, x_prime):
        """(f, g, ġ) at the contact point with ``objective_point: contact``, else None; for an
        objective that acts at every near pair (``maximize_pfl_speed``, pfl_speed.py) always,
        with the path's x′ [m/s] (ẋ_d at σ = 1)."""
        if getattr(self.controller.objective, "acts_at_contacts", False):
            points = None if contact is None else self._cycle_points
            return self.pfl_subtask.subtask(state, points, t, x_prime, self.controller.gains.k)
        if self.config.objective_point != "contact":
            return None
        contact_subtask = self.contact_subtask
        contact_subtask.objective, contact_subtask.gain = self.controller.objective, self.controller.gains.k
        return contact_subtask.subtask(state, contact, t)

    def _governor_constraints(self, state, contact) -> ConstraintTable:
        """The governor's constraints (governor.ConstraintTable): row 0 the closest pair, rows
        1 and 2 the closest pairs of the two next closest links to the same body point
        (``_neighbour_links``) that may bind (the closest pair often switches between them, and the
        governor's target must not jump when it does). The two neighbours are evaluated on
        alternate cycles (each costs a contact evaluation); the other's row, a and b included,
        is then one cycle old, a change of a, b and v_max far below the governor's tolerance
        at 1 kHz. Rows 3 + b: the closest pair of every other body point b within
        pfl_distance (a second face approached while the first is closer must bind before it
        becomes the closest), refreshed in turn, ``OTHER_BODIES_PER_CYCLE`` a cycle: a row is
        at most ⌈(N − 1)/2⌉ cycles old for N body points. Rows 3 + N + b: body point b's
        closest pair of the next closest link, refreshed with row 3 + b (``_second_link``): the
        body point's closest pair switches to it (the UR5's walking person: the face's closest
        link jumped from the forearm to a wrist link 2.5× faster); it binds only once it may
        become the closest within margin_time (``C_PARTNER``: its distance beyond the closest
        pair's at most margin_time times its faster approach; governor.py). Every
        refreshed row is packed, and its ``_may_bind`` decided, in one compiled call
        (constraint_rows.py)."""
        bodies = len(self._cycle_points) if self._cycle_points is not None else 1
        table, rows = self._constraint_table, self._constraint_rows
        size = 3 + 2 * bodies
        if table is None or table.rows.shape[0] != size:
            table = self._constraint_table = ConstraintTable(self.model.n, size)
            table.rows[3 + bodies:, C_PARTNER] = 4 + np.arange(bodies)   # row 3 + N + b: 3 + b's
            self._body_constraints = {}
        if rows is None or rows.size != size or rows.monitor is not self.contact_monitor:
            rows = self._constraint_rows = ConstraintRows(self.contact_monitor, size)
        rows.begin()
        pending = []                       # (cache, its key, entry before ``within``, request)
        self._other_body_constraints(state, contact, rows, bodies, pending)
        monitor, cache, kept = self.contact_monitor, self._neighbour_constraints, rows.kept
        self._governor_cycle += 1
        for side, link in enumerate(self._neighbour_links(contact)):
            row = 1 + side
            if not 0 <= link < len(monitor.link_names):
                kept[row] = 0.0
                continue
            key = (link, contact.body_index)
            cached = cache.get(side)
            if (cached is None or cached[0] != key or cached[1] < self._governor_cycle - 1
                    or (self._governor_cycle + side) % 2 == 0):
                pair = monitor.link_pair(link, contact.body_index)
                if pair < 0:                # a link without collision pairs
                    cache[side] = (key, self._governor_cycle, False)
                    kept[row] = 0.0
                    continue
                pending.append((cache, side, (key, self._governor_cycle), rows.request(state, row, pair)))
            else:
                kept[row] = 1.0 if cached[2] else 0.0
        within = rows.pack(state, contact, table, self.governor.settings.pfl_distance,
                           self._margin_time)
        for entries, key, entry, request in pending:
            entries[key] = (*entry, bool(within[request]))
        return table

    def _neighbour_links(self, contact) -> tuple:
        """Rows 1 and 2 of ``_governor_constraints``: the two links next closest to the closest
        pair's body point (-1 where the arm has fewer), the links the closest pair switches to.
        Not the links before and after in the monitor's order: on a branching chain (a hand
        with two fingers) those need not be the neighbours, and the pair jumps past them."""
        links = self.contact_monitor.next_closest_links(contact.body_index, contact.link_index, 2)
        return tuple(links) + (-1,) * (2 - len(links))

    def _may_bind(self, contact, state) -> bool:
        """Whether ``contact`` is within the distance from which it may bind: its
        ``acting_distance`` for the fastest approach its point can have within the joint speed
        limits, or at the joint speeds of ``state`` where they are higher (an objective that
        exceeds the limits), Σ_i |(J_cᵀu_c)_i|·max(q̇_max,i, |q̇_i|) (constraint_rows.may_bind,
        which ``_governor_constraints`` applies to every other row); the kernel then takes the
        commanded a and b."""
        return bool(may_bind(contact.packed, self.model.limits.velocity, state.qd,
                             self.governor.settings.pfl_distance, self._margin_time))

    def _other_body_constraints(self, state, contact, rows: ConstraintRows, bodies: int,
                                pending: list) -> None:
        """Rows 3 + b and 3 + N + b of ``_governor_constraints``: body point b's closest pair
        and that of its next closest link (cache key N + b), requested on its turn (or when its
        row is older than a round), kept (a, b, v_max included) between."""
        cache, cycle, kept = self._body_constraints, self._governor_cycle, rows.kept
        monitor = self.contact_monitor
        stride = max(1, -(-(bodies - 1) // OTHER_BODIES_PER_CYCLE))
        closest = contact.body_index
        for body in range(bodies):
            row = 3 + body
            if body == closest:
                kept[row] = kept[row + bodies] = 0.0     # rows 0–2 hold them
                cache.pop(body, None)
                cache.pop(bodies + body, None)
                continue
            cached, second = cache.get(body), cache.get(bodies + body)
            if cached is None or cached[0] <= cycle - stride or (cycle + body) % stride == 0:
                pair = monitor.body_pair(body)
                pending.append((cache, body, (cycle,), rows.request(state, row, pair)))
                pair = self._second_link(pair, body)
                if pair < 0:
                    cache[bodies + body], kept[row + bodies] = (cycle, False), 0.0
                else:
                    pending.append((cache, bodies + body, (cycle,),
                                    rows.request(state, row + bodies, pair)))
            else:
                kept[row] = 1.0 if cached[1] else 0.0
                kept[row + bodies] = 1.0 if second is not None and second[1] else 0.0

    def _second_link(self, pair: int, body: int) -> int:
        """The closest pair of body point ``body``'s next closest link after that of ``pair``
        (its closest pair), or -1 where there is none."""
        monitor = self.contact_monitor
        links = monitor.next_closest_links(body, monitor._object_link[monitor._pairs[pair][0]], 1)
        return monitor.link_pair(links[0], body) if links else -1

    def _governed_step(self, state, t, u, u_rate, restarted, check, contact, person, points_check,
                       path_time, x_d, x_prime, x_second, dt):
        """``step`` with the speed governor (module docstring; governor.py), the path sampled
        by ``_governed_reference``."""
        governor = self.governor
        controller = self.controller
        subtask = self._contact_point_subtask(state, contact, t, x_prime)
        near = contact is not None and self._may_bind(contact, state)
        scaling = governor.self_motion
        force_objective = None
        if subtask is None and (near or scaling.value != 1.0 or scaling.rate != 0.0):
            objective, k = controller.objective, controller.gains.k
            if objective.kernel_objective == FORCE_MEASURE:   # g evaluated in the kernel
                force_objective = (float(k) if objective.ascend else -float(k), u, u_rate)
            else:
                subtask = objective.subtask(state, unit_direction(u), u_rate, k)
        table = self._governor_constraints(state, contact) if near else None
        limits = controller.limits
        speed_limit = self._joint_speed_limit
        if speed_limit is None or speed_limit[1] != limits.speed_limit_fraction:
            speed_limit = self._joint_speed_limit = (self.model.limits.velocity, limits.speed_limit_fraction)
        cycle, xd_d, xdd_d, subtask = governor.govern(
            dt, path_time, person, state, x_prime, x_second, controller.damping, table, subtask,
            force_objective, speed_limit)
        out = controller.compute_from_state(state, x_d, xd_d, xdd_d, u, u_rate, subtask)
        return Step(state, out, restarted, check, contact, person, points_check,
                    cycle.speed_scaling, path_time, cycle)

"""Speed governor for power and force limiting (ISO/TS 15066): the path slows down only as
much as the permissible approach speed at the contact point requires (docs/speed-governor.md). Not a certified safety function.

Time scaling. The trajectory's own time τ [s] advances at the speed scaling σ ∈ [0, 1]
(τ̇ = σ; UR's speed_scaling convention: 1 = full speed, 0 = stopped on the path). With the
trajectory's x(τ), x′ = dx/dτ, x″ = d²x/dτ² (``trajectory.py``):

    x_d = x(τ),   ẋ_d = σ x′,   ẍ_d = σ² x″ + σ̇ x′                    (``scaled_reference``)

The bound. At the contact point (``contact.py``: u_c, J_c, v_max) the commanded approach
speed is predicted from the two parts of the commanded joint velocity, the main task's
J⁺ẋ_d and the self-motion's N g (eq. (3)–(4)):

    v_pred = σ a + s b,   a = u_cᵀJ_cJ⁺x′,   b = u_cᵀJ_cN g              (``approach_speeds``)

with V = safety_factor · v_max the budget [m/s] and s ∈ [0, 1] the self-motion's own scale:

    s* = min(1, β·max(V − max(a, 0), 0) / b)  (b > 0; self_motion_budget.py, β = 0.5)
    σ* = clamp((V − s·max(b, 0)) / a, 0, 1)   (a > 0; a ≤ 0: the path recedes, σ* = 1)

The self-motion, whatever the objective, takes only a share of what the path leaves at full
speed (the path has priority: σ* = 1 where a ≤ V once s is at s*; where a > V the
self-motion stops; docs/speed-governor.md for why). A receding self-motion (b < 0) is not
credited to the path, nor a receding path (a < 0) to the self-motion: either may turn. The
self-motion is scaled as limits.py scales it for the joint speeds, so that eq. (4) stays
consistent with the g applied: g ← s g, ġ ← s ġ + ṡ g. A pair binds from its acting distance
on (below); farther, or while no person was ever seen, σ* = s* = 1. If the person input goes stale after one was
seen, σ* = s* = min(``stale_scaling``, the value held when it went stale): missing data
never makes the arm faster.

σ and s follow their targets with bounded rates and accelerations (``follower.py``: the
stopping time and distance, and why x_d, ẋ_d = σx′, ẍ_d = σ²x″ + σ̇x′ are one curve).

Acting before the zone. σ needs up to ``entry_time`` (0.072 s) to fall from 1 to a σ*, and
meanwhile a pair approaching at v₁ = max(a, 0) + max(b, 0) (full path and self-motion speed)
closes v₁·(entry_time + dt). So a pair binds from

    d ≤ pfl_distance + v₁ · (entry_time + dt)                       (``acting_distance``)

on, and σ is at its σ* when the pair reaches ``pfl_distance``: v_c ≤ V holds at every sample
within pfl_distance, entries included (not only from T_stop after each entry), up to the
controller's tracking. The session evaluates every pair within that distance for its fastest
approach (``ControlSession._may_bind``), a superset; the kernel applies each with its a and b.
Until the closest pair is within pfl_distance the reason stays ``FAR`` and no V or prediction
is reported (σ* may already be below 1): the reported zone is pfl_distance, as before.
Within pfl_distance v_max is the controller-aware v_max,ISO/κ: V falls by κ at the boundary,
and meanwhile v_c ≤ safety_factor·κ·v_max < v_max for κ < 1/safety_factor.

Looking ahead (docs/speed-governor.md). a and b change while σ follows its target: a path
accelerating from rest within pfl_distance, a link sliding past a face (u_c turns; on the
Panda a goes from receding to approaching at ~9 m/s²), a new g*. So each row's a and b are
looked ahead by their measured rates (``ahead_speed``): b ← b + margin_time·max(ḃ, 0) and
a ← a + T_a·max(ȧ, 0), with ȧ = (a − a_before)/age from the youngest row of the last cycle
that held the same pair (link, body point; ``pair_rates.previous_row``; 0 for a new pair). The
self-motion is charged at the highest scale it may have meanwhile, s̄ = max(s,
s*_i), or by what it measurably adds, r = v_c − σ_before·a (v_c of q̇; ``C_MEASURED``):
σ* = clamp((V − max(s̄·b, r, 0))/a, 0, 1). A falling a or b is not credited.

A rising σ (``path_look_ahead``). T_a = margin_time holds for σ at rest; a σ rising at σ̇ > 0
must first stop rising (σ̇/J more) and rises meanwhile to σ̂ = min(1, σ + σ̇²/(2J)), and a
path-driven ȧ grows with σ (a changes per path time). So T_a = (margin_time + σ̇/J)·σ̂/σ
(the ratio at most 2): a receding neighbour released σ while the Panda's hand turned toward
the face (1.055·v_max). A pair binds from the acting distance of max(a⁺ + b⁺, −ḋ), −ḋ the
measured closing speed (``C_CLOSING``): a person who walks into the arm closes faster.

The strict cap (``strict_scale``; self_motion_budget.py). A b that grows faster than s can
fall (``minimize_effective_mass`` after the Panda's lap, the path at rest: 2.8·v_max) is
capped: the s applied is at most the largest s_N with σ·max(a, 0) + s_N·b ≤ V at every row
within its acting distance (this cycle's σ, a, b); the follower goes on from s_N (its rate
at most 0): s drops at once and rises smoothly.

Switches of the closest pair. The targets are the smallest over the closest pair, the closest
pairs of the two next closest links to its body point and, for every other body point, its
closest pair and that of its next closest link (``ControlSession._governor_constraints``;
``C_PARTNER``): a closest pair switches to one of them, whose constraint was already active.

The joint speeds. σ* ≤ σ_q, the largest σ at which the path's own joint velocity σJ⁺x′
stays within speed_limit_fraction·q̇_max (``limits.path_speed_scaling``; limits.py can only
stop the self-motion): a posture the self-motion reached may need the path slower. And s is
at most s_q, the largest s at which σJ⁺x′ + s·N g stays within them
(``self_motion_budget.self_motion_speed_scale``; the strict cap's rule: s drops at once and
rises smoothly): on the UR5, minimize_effective_mass's g asked for several times the joint
speeds, limits.py's scale of N g jumped between 0.01 and 1 from cycle to cycle and the arm's
self-motion lagged its command, v_c exceeding σa + s·b by up to 15 % of V; r above charges
what remains of such a lag.

One compiled call per cycle. While the governor acts, ``SpeedGovernor.govern`` runs the cycle
in one kernel, ``governed_cycle`` (g, J⁺ and N once, a and b of every refreshed row of a
``ConstraintTable``, the targets, both followers, the scaled reference and g), made of the
kernels the Python API uses: tested against the plain-Python composition
(test/core/safety/test_governor_cycle.py). At rest at 1 with targets of 1 nothing is called.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from .contact import (P_APPROACH_SPEED, P_BODY_INDEX, P_DIRECTION, P_DISTANCE, P_JACOBIAN, P_LINK,
                      P_PERMISSIBLE_SPEED, packed_size)
from ..numerics.jit import jit
from ..robot.model import AXES_RATE_ROWS, AXES_ROWS, J_ROWS, JDOT_ROWS, kernel_vector
from ..control.objectives import force_measure_terms
from .pair_rates import ahead_speed, previous_row
from .person import PERSON_FRESH, PERSON_STALE
from .self_motion_budget import BUDGET_SHARE, budgeted_scale, capped_scale, self_motion_speed_scale
from ..numerics.pseudo_inverse import pseudo_inverse_into
from ..numerics.small_linalg import dot
from .approach_speed import (approach_speeds, approach_speeds_of,  # noqa: F401 (public API)
                             damped_path_speed_scaling)
from .follower import (ACCELERATION_LIMIT, RATE_LIMIT, ScaleFollower, _larger, _smaller,  # noqa: F401
                       entry_time, follow, path_look_ahead, stop_time, stopping_distance)

GOVERNORS = ("off", "iso_ts_15066")
#: relative tolerance of the bound v_c ≤ safety_factor·v_max on the SIMULATED approach speed (the
#: controller tracks σJ⁺x′ + sNg up to its feedback terms); measured ≤ 0.5 % (docs/speed-governor.md)
BOUND_TOLERANCE = 0.01

# reasons of the target (``GovernorState.reason``)
NO_PERSON, FAR, LIMITED, STALE = "no_person", "far", "iso_ts_15066", "stale"


@dataclass(frozen=True)
class GovernorSettings:
    """Args:
        mode: ``off`` (σ ≡ 1: the controller as without a governor) or ``iso_ts_15066``.
        safety_factor: the predicted approach speed is kept ≤ safety_factor · v_max, in (0, 1].
        pfl_distance: m; the governor acts while the nearest person point is this close.
        stale_scaling: σ (at most) while the person input is stale after one was seen, [0, 1].
    """

    mode: str = "off"
    safety_factor: float = 0.8
    pfl_distance: float = 0.3
    stale_scaling: float = 0.25

    def __post_init__(self):
        if self.mode not in GOVERNORS:
            raise InvalidInput(f"parameter speed_governor must be one of {', '.join(GOVERNORS)}, "
                               f"got {self.mode!r}")
        for name, low, high, low_open in (("safety_factor", 0.0, 1.0, True),
                                          ("pfl_distance", 0.0, math.inf, False),
                                          ("stale_scaling", 0.0, 1.0, False)):
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            ok = ok and (value > low if low_open else value >= low) and value <= high
            if not ok:
                bounds = f"in {'(' if low_open else '['}{low:g}, {high:g}]" if math.isfinite(high) else ">= 0"
                raise InvalidInput(f"parameter {name} must be a finite number {bounds}, got {value!r}")

    @property
    def active(self) -> bool:
        return self.mode != "off"


def scaled_reference(sigma: float, sigma_rate: float, x, x_prime, x_second):
    """(x_d [m], ẋ_d = σx′ [m/s], ẍ_d = σ²x″ + σ̇x′ [m/s²])."""
    return x, sigma * x_prime, (sigma * sigma) * x_second + sigma_rate * x_prime


# --- the constraints -----------------------------------------------------------------------
#: rows of a ``ConstraintTable``: the closest pair, then the closest pairs of the links before
#: and after its link (``ControlSession``)
CONSTRAINT_ROWS = 3
# columns of ``ConstraintTable.rows``: in use, a and b to be computed from the packed contact
# this cycle, then d [m], v_max, a, b [m/s]; the pair's key (link, body point; 0: none), the age of
# a and b [s] (time since they were computed) and their rates ȧ, ḃ [m/s²] (``previous_row``)
(C_ACTIVE, C_FRESH, C_DISTANCE, C_PERMISSIBLE_SPEED, C_PATH_SPEED, C_SELF_MOTION_SPEED, C_KEY,
 C_AGE, C_PATH_SPEED_RATE, C_SELF_MOTION_SPEED_RATE, C_PARTNER, C_CLOSING, C_MEASURED) = range(13)
COLUMNS = C_MEASURED + 1   # C_PARTNER: 1 + the row of the body point's closest pair (0: none);
#     C_CLOSING: −ḋ [m/s] measured, the person's own motion included; C_MEASURED: r [m/s]
#     (module docstring, "Looking ahead")
#: keys of a pair in C_KEY: 1 + link · PAIR_KEY_STRIDE + body point
PAIR_KEY_STRIDE = 1 << 16


@jit
def acting_distance(pfl_distance, path_speed, self_motion_speed, margin_time):
    """pfl_distance + v₁·margin_time [m], v₁ = max(a, 0) + max(b, 0) [m/s] the pair's approach
    speed at full path and self-motion speed, margin_time = ``entry_time`` + dt [s]: the
    distance from which the pair binds (module docstring, "Acting before the zone")."""
    return pfl_distance + (_larger(path_speed, 0.0) + _larger(self_motion_speed, 0.0)) * margin_time


@jit
def constraint_targets(rows, safety_factor, pfl_distance, self_motion_scale, margin_time,
                       sigma, sigma_rate, acceleration_limit):
    """(σ*, s*): the smallest targets over the active ``rows`` (``ConstraintTable`` columns)
    within their ``acting_distance`` (``pfl_distance`` [m] plus ``margin_time`` [s] of their
    approach), with V = safety_factor·v_max, a looked ahead over ``path_look_ahead`` (σ, σ̇
    [1/s] of this cycle, J = ``acceleration_limit`` [1/s²]) and b over margin_time
    (``ahead_speed``) and the highest self-motion scale s̄ = max(s, s*_i) that s may have
    meanwhile (it moves from s of the last cycle toward s* ≤ s*_i); module docstring:
    s*_i = ``budgeted_scale`` (s*_i·b ≤ β·max(V − max(a, 0), 0), self_motion_budget.py),
    σ* = clamp((V − max(s̄·b, r, 0))/a, 0, 1), r the measured ``C_MEASURED``."""
    path_target = self_target = 1.0
    path_margin = path_look_ahead(margin_time, sigma, sigma_rate, acceleration_limit)
    for i in range(rows.shape[0]):
        a = ahead_speed(rows[i, C_PATH_SPEED], rows[i, C_PATH_SPEED_RATE], path_margin)
        b = ahead_speed(rows[i, C_SELF_MOTION_SPEED], rows[i, C_SELF_MOTION_SPEED_RATE], margin_time)
        if (rows[i, C_ACTIVE] == 0.0
                or rows[i, C_DISTANCE] > acting_distance(pfl_distance, _larger(
                    _larger(a, 0.0) + _larger(b, 0.0), rows[i, C_CLOSING]), 0.0, margin_time)):
            continue
        partner = int(rows[i, C_PARTNER]) - 1     # a next closest link binds once it may become
        if partner >= 0 and rows[partner, C_ACTIVE] != 0.0 and rows[i, C_DISTANCE] - rows[  # closest
                partner, C_DISTANCE] > margin_time * _larger(a + b - rows[partner, C_PATH_SPEED]
                                                             - rows[partner, C_SELF_MOTION_SPEED], 0.0):
            continue
        budget = safety_factor * rows[i, C_PERMISSIBLE_SPEED]
        highest = budgeted_scale(budget, a, b, BUDGET_SHARE)
        self_target = _smaller(self_target, highest)
        charged = _larger(_larger(self_motion_scale, highest) * b, rows[i, C_MEASURED])
        remaining = budget - _larger(charged, 0.0)
        if a > 0.0:
            path_target = _smaller(path_target, _smaller(_larger(remaining / a, 0.0), 1.0))
    return path_target, self_target


@jit
def strict_scale(rows, safety_factor, pfl_distance, scale, sigma, margin_time):
    """The self-motion scale applied this cycle: s capped, at every active row within its
    ``acting_distance``, to σ·max(a, 0) + s·b ≤ safety_factor·v_max with this cycle's σ, a
    and b (``self_motion_budget.capped_scale``, "The strict cap")."""
    for i in range(rows.shape[0]):
        a, b = rows[i, C_PATH_SPEED], rows[i, C_SELF_MOTION_SPEED]
        if (rows[i, C_ACTIVE] != 0.0
                and rows[i, C_DISTANCE] <= acting_distance(pfl_distance, a, b, margin_time)):
            scale = capped_scale(scale, safety_factor * rows[i, C_PERMISSIBLE_SPEED], sigma * a, b)
    return scale


class ConstraintTable:
    """The arm points the governor limits in one cycle: row i of ``contacts`` a contact's packed
    values (contact.py), row i of ``rows`` the columns C_*; a row not refreshed keeps its values."""

    __slots__ = ("contacts", "rows")

    def __init__(self, n: int, rows: int = CONSTRAINT_ROWS):
        self.contacts = np.zeros((rows, packed_size(n)))
        self.rows = np.zeros((rows, COLUMNS))

    def refresh(self, row: int, contact) -> None:
        """Row ``row`` is ``contact`` (a ``Contact``), its a and b computed this cycle."""
        self.contacts[row] = contact.packed
        self.rows[row, C_ACTIVE] = self.rows[row, C_FRESH] = 1.0

    def keep(self, row: int, active: bool) -> None:
        """Row ``row`` keeps its values; ``active``: it is a constraint this cycle."""
        self.rows[row, C_ACTIVE], self.rows[row, C_FRESH] = (1.0 if active else 0.0), 0.0


# --- the governed cycle, compiled ------------------------------------------------------------
# the sub-task g of ``governed_cycle``: none, given (``cycle[V_G…]``), or the force objective's
SUBTASK_NONE, SUBTASK_GIVEN, SUBTASK_FORCE_MEASURE = 0, 1, 2
# ``settings`` of ``governed_cycle``
(K_SIGNED_GAIN, K_SIGMA_THRESHOLD, K_LAMBDA_MAX, K_SAFETY_FACTOR, K_PFL_DISTANCE, K_RATE_LIMIT,
 K_ACCELERATION_LIMIT, K_ENTRY_TIME, K_SPEED_FRACTION, K_VELOCITY_LIMIT) = range(10)   # K_VELOCITY_LIMIT: n values
# the ``cycle`` array of ``governed_cycle`` (in and out): scalars, then ẋ_d, ẍ_d, g, ġ
(V_SIGMA, V_SIGMA_RATE, V_SCALE, V_SCALE_RATE, V_DT, V_PATH_TARGET, V_SELF_TARGET, V_PREDICTED,
 V_BUDGET, V_VALUE, V_APPLIED_SCALE, V_JOINT_SCALING) = range(12)
V_XD, V_XDD, V_G = 12, 15, 18


def cycle_size(n: int) -> int: return V_G + 2 * n  # noqa: E704


@jit
def governed_cycle(state, u_in, u_rate, settings, subtask, contacts, rows, constrained, x_prime,
                   x_second, cycle):
    """One governor cycle (module docstring) in ``cycle``; returns whether g and ġ were scaled.
    state: ``ArmState.values``; u_in (not yet unit), u̇ [1/s]: the force direction, for the
    compiled force objective; settings: the K_* values; subtask: SUBTASK_*; contacts, rows: a
    ``ConstraintTable`` (its fresh rows get d, v_max, a, b here); constrained: the targets are
    the table's, else ``cycle[V_PATH_TARGET]``, ``cycle[V_SELF_TARGET]`` as given; either at
    most σ_q (``cycle[V_JOINT_SCALING]``); x′ [m/s], x″ [m/s²] at τ. ``cycle`` in: this
    cycle's σ and s, σ̇, ṡ of the last, dt [s] (the given targets, g, ġ); out: the next σ, s
    with the rates to them, σ*, s*, σa + s·b and V of row 0 (NaN unless constrained), f,
    ẋ_d = σx′, ẍ_d = σ²x″ + σ̇x′, and g ← s g, ġ ← s ġ + ṡ g when scaled ("One curve")."""
    n = state.shape[1]
    g, g_rate = cycle[V_G:V_G + n], cycle[V_G + n:V_G + 2 * n]
    if subtask == SUBTASK_FORCE_MEASURE:     # u normalised as the controller's kernel does
        u_norm = math.sqrt(dot(u_in, u_in))
        u = u_in / u_norm
        cycle[V_VALUE] = force_measure_terms(state[J_ROWS:J_ROWS + 3], state[JDOT_ROWS:JDOT_ROWS + 3],
                                             state[AXES_ROWS:AXES_ROWS + 3],
                                             state[AXES_RATE_ROWS:AXES_RATE_ROWS + 3], u, u_rate,
                                             g, g_rate)
        gain = settings[K_SIGNED_GAIN]
        for i in range(n):
            g[i] *= gain
            g_rate[i] *= gain
    cycle[V_PREDICTED] = cycle[V_BUDGET] = math.nan
    joint_scale = 1.0
    if constrained:
        J = state[J_ROWS:J_ROWS + 3]
        m = J.shape[0]
        J_pinv, A_inv, N = np.empty((n, m)), np.empty((m, m)), np.empty((n, n))
        pseudo_inverse_into(J, settings[K_SIGMA_THRESHOLD], settings[K_LAMBDA_MAX], J_pinv, A_inv, N)
        w = np.empty(n)
        dt = cycle[V_DT]
        keys, ages = rows[:, C_KEY].copy(), rows[:, C_AGE] + dt
        path_speeds, self_speeds = rows[:, C_PATH_SPEED].copy(), rows[:, C_SELF_MOTION_SPEED].copy()
        distances = rows[:, C_DISTANCE].copy()
        for i in range(rows.shape[0]):
            rows[i, C_AGE] += dt
            if rows[i, C_ACTIVE] == 0.0 or rows[i, C_FRESH] == 0.0:
                continue
            packed = contacts[i]
            for j in range(n):               # w = J_cᵀu_c, summed as mat_t_vec does
                total = 0.0
                for c in range(3):
                    total += packed[P_JACOBIAN + c * n + j] * packed[P_DIRECTION + c]
                w[j] = total
            a, b = approach_speeds_of(w, J_pinv, N, x_prime, g)
            rows[i, C_DISTANCE] = packed[P_DISTANCE]
            rows[i, C_PERMISSIBLE_SPEED] = packed[P_PERMISSIBLE_SPEED]
            rows[i, C_PATH_SPEED], rows[i, C_SELF_MOTION_SPEED] = a, b
            key = 1.0 + packed[P_LINK] * PAIR_KEY_STRIDE + packed[P_BODY_INDEX]
            before = previous_row(key, keys, ages)
            rows[i, C_PATH_SPEED_RATE] = rows[i, C_SELF_MOTION_SPEED_RATE] = rows[i, C_CLOSING] = 0.0
            if before >= 0:
                rows[i, C_CLOSING] = (distances[before] - packed[P_DISTANCE]) / ages[before]
                rows[i, C_PATH_SPEED_RATE] = (a - path_speeds[before]) / ages[before]
                rows[i, C_SELF_MOTION_SPEED_RATE] = (b - self_speeds[before]) / ages[before]
            rows[i, C_KEY], rows[i, C_AGE] = key, 0.0
            # r = v_c − σ_before·a: the measured approach beyond the path's (σ of the cycle before)
            rows[i, C_MEASURED] = packed[P_APPROACH_SPEED] - (cycle[V_SIGMA] - cycle[V_SIGMA_RATE] * dt) * a
        cycle[V_PATH_TARGET], cycle[V_SELF_TARGET] = constraint_targets(
            rows, settings[K_SAFETY_FACTOR], settings[K_PFL_DISTANCE], cycle[V_SCALE],
            settings[K_ENTRY_TIME] + cycle[V_DT], cycle[V_SIGMA], cycle[V_SIGMA_RATE],
            settings[K_ACCELERATION_LIMIT])
        cycle[V_BUDGET] = settings[K_SAFETY_FACTOR] * rows[0, C_PERMISSIBLE_SPEED]
        joint_scale = self_motion_speed_scale(J_pinv, N, cycle[V_SIGMA], x_prime, g,
                                              settings[K_VELOCITY_LIMIT:], settings[K_SPEED_FRACTION])
    cycle[V_PATH_TARGET] = min(cycle[V_PATH_TARGET], cycle[V_JOINT_SCALING])   # σ* ≤ σ_q
    dt, rate_limit, acceleration_limit = cycle[V_DT], settings[K_RATE_LIMIT], settings[K_ACCELERATION_LIMIT]
    sigma, s = cycle[V_SIGMA], cycle[V_SCALE]          # the values of this cycle (planned before)
    s_rate_before = cycle[V_SCALE_RATE]
    if constrained:                                    # the strict cap: s drops at once, if need be
        capped = strict_scale(rows, settings[K_SAFETY_FACTOR], settings[K_PFL_DISTANCE], s, sigma,
                              settings[K_ENTRY_TIME] + dt)
        capped = _smaller(capped, joint_scale)          # and within the joint speed limits
        if capped < s:
            s, s_rate_before = capped, _smaller(s_rate_before, 0.0)
    cycle[V_APPLIED_SCALE] = s
    s_next, s_rate = follow(s, s_rate_before, cycle[V_SELF_TARGET], dt, rate_limit,
                            acceleration_limit)
    sigma_next, sigma_rate = follow(sigma, cycle[V_SIGMA_RATE], cycle[V_PATH_TARGET], dt,
                                    rate_limit, acceleration_limit)
    cycle[V_SIGMA], cycle[V_SIGMA_RATE] = sigma_next, sigma_rate
    cycle[V_SCALE], cycle[V_SCALE_RATE] = s_next, s_rate
    if constrained:
        cycle[V_PREDICTED] = sigma * rows[0, C_PATH_SPEED] + s * rows[0, C_SELF_MOTION_SPEED]
    for c in range(3):
        cycle[V_XD + c] = sigma * x_prime[c]
        cycle[V_XDD + c] = (sigma * sigma) * x_second[c] + sigma_rate * x_prime[c]
    if subtask == SUBTASK_NONE or (s == 1.0 and s_rate == 0.0):
        return False
    for i in range(n):                       # eq. (4) consistent with the g applied (limits.py)
        g_rate[i] = s * g_rate[i] + s_rate * g[i]
        g[i] = s * g[i]
    return True


@dataclass(slots=True)
class GovernorState:
    """One cycle of the governor: σ and σ̇ [1/s], τ [s], the self-motion scale s and ṡ [1/s],
    σ's target and why, the predicted approach speed σa + s·b and the budget V [m/s] (NaN
    while not limiting)."""

    speed_scaling: float
    speed_scaling_rate: float
    path_time: float
    self_motion_scale: float
    self_motion_scale_rate: float
    target: float
    reason: str
    predicted_approach_speed: float = math.nan
    speed_budget: float = math.nan


class SpeedGovernor:
    """σ, s and the path time of one run (module docstring). ``settings`` may be replaced
    between cycles (runtime parameters); the followers keep their state."""

    def __init__(self, settings: GovernorSettings):
        self.settings = settings
        self.path = ScaleFollower()
        self.self_motion = ScaleFollower()
        self.lag = 0.0              # ∫(1 − σ) dt [s]: τ = elapsed time − lag
        self._sigma_before = 1.0    # σ of the last cycle (``advance``'s trapezoid)
        self._ceiling = None        # σ and s held when the person went stale
        self._last_time = None
        self._cycle = self._idle_table = None            # ``govern``'s work arrays
        self._settings_key = self._settings_values = None
        self._constrained = False   # the last ``govern`` had a table (its rows' ages are current)

    def restart(self) -> None:
        """A new episode (trajectory restarted): τ from 0; σ and s keep their values, at rest."""
        self.lag = 0.0
        self.path.rate = self.self_motion.rate = 0.0
        self._last_time = None
        self._constrained = False

    def advance(self, time: float, moving: bool = True) -> float:
        """Integrate τ̇ = σ up to ``time`` [s]: σ ran linearly from the last cycle's value to this
        cycle's (planned then, ``path.value``), so ∫σ dt is the trapezoid, exactly; returns dt
        [s]. ``moving`` False: the trajectory is held (its time accounted for elsewhere)."""
        dt = 0.0 if self._last_time is None else max(time - self._last_time, 0.0)
        self._last_time = time
        if moving:
            self.lag += (1.0 - 0.5 * (self._sigma_before + self.path.value)) * dt
        self._sigma_before = self.path.value
        return dt

    def _status_targets(self, status: str):
        """(σ*, s*, reason) when the person ``status`` (``person.py``) decides alone — no person,
        or stale (σ* = s* = min(stale_scaling, the values held when it went stale)) — else
        None: a fresh person, the constraints decide."""
        if status == PERSON_STALE:
            if self._ceiling is None:
                self._ceiling = (self.path.value, self.self_motion.value)
            stale = self.settings.stale_scaling
            return min(stale, self._ceiling[0]), min(stale, self._ceiling[1]), STALE
        self._ceiling = None
        if status != PERSON_FRESH:
            return 1.0, 1.0, NO_PERSON
        return None

    def targets(self, status: str, constraints, period: float = 1e-3):
        """(σ*, s*, reason, V of the first constraint) for the person ``status`` (``person.py``)
        and ``constraints``: (contact, a, b[, ȧ, ḃ[, −ḋ[, r]]]) per arm point near the person,
        the closest pair first, with a, b [m/s] of ``approach_speeds``, their rates [m/s²], the
        measured closing speed −ḋ and r [m/s] (0 if not given; ``previous_row``), each binding within
        its ``acting_distance`` (one ``period`` [s] included): the smallest targets."""
        decided = self._status_targets(status)
        if decided is not None:
            return (*decided, math.nan)
        if not constraints:          # fresh, but no arm point within pfl_distance
            return 1.0, 1.0, FAR, math.nan
        settings, path = self.settings, self.path
        path_target, self_target = constraint_targets(
            _constraint_rows(constraints), settings.safety_factor, settings.pfl_distance,
            self.self_motion.value, self._margin_time(period), path.value, path.rate,
            path.acceleration_limit)
        first = constraints[0][0]
        if first.distance > settings.pfl_distance:    # acting before the zone: no V reported
            return path_target, self_target, FAR, math.nan
        return path_target, self_target, LIMITED, settings.safety_factor * first.permissible_speed

    def _margin_time(self, period: float) -> float:     # entry_time + one period [s]
        return entry_time(self.path.rate_limit, self.path.acceleration_limit) + period

    def update(self, dt: float, path_time: float, status: str, constraints=(),
               joint_speed_scaling: float = 1.0, self_motion_speed_scaling: float = 1.0) -> GovernorState:
        """One cycle in Python, from ``targets``: the σ and s of this cycle (planned the cycle
        before) with the rates chosen now for the next dt [s] (module docstring, "One curve");
        ``path_time`` τ [s] is reported; the prediction σa + s·b is that of the first (closest)
        constraint; s at most s_q = ``self_motion_speed_scaling`` near the person.
        ``govern`` is the same cycle compiled, as the session runs it."""
        path_target, self_target, reason, budget = self.targets(status, constraints, dt)
        path_target = min(path_target, joint_speed_scaling)    # σ* ≤ σ_q
        sigma, s = self.path.value, self.self_motion.value     # this cycle's, planned before
        if reason in (LIMITED, FAR) and constraints:           # the strict cap (``strict_scale``)
            capped = strict_scale(_constraint_rows(constraints), self.settings.safety_factor,
                                  self.settings.pfl_distance, s, sigma, self._margin_time(dt))
            capped = min(capped, self_motion_speed_scaling)
            if capped < s:
                s = self.self_motion.value = capped
                self.self_motion.rate = min(self.self_motion.rate, 0.0)
        self.self_motion.step(self_target, dt)
        self.path.step(path_target, dt)
        predicted = math.nan
        if reason == LIMITED:
            _, a, b = constraints[0][:3]
            predicted = sigma * a + s * b
        return GovernorState(sigma, self.path.rate, path_time, s, self.self_motion.rate,
                             path_target, reason, predicted, budget)

    def govern(self, dt: float, path_time: float, status: str, state, x_prime, x_second, damping,
               table: ConstraintTable | None = None, subtask=None, force_objective=None,
               joint_speed_limit=None):
        """One cycle in one kernel call (``governed_cycle``): the targets from the fresh and
        kept rows of ``table`` (None: no arm point within pfl_distance; the person ``status``
        decides), σ and s advanced by dt [s], and the scaled reference.

        Args:
            state: the cycle's ``ArmState``; x_prime, x_second: x′ [m/s], x″ [m/s²] at τ.
            damping: the controller's ``DampingSettings`` (J⁺ and N as in eq. (2)–(4)).
            subtask: (f, g [rad/s], ġ [rad/s²]) of the self-motion, or None; else
            force_objective: (signed gain ±k, u, u̇ [1/s]) to evaluate the compiled force
                objective's g (objectives.py) in the kernel, as the controller's would.
            joint_speed_limit: (q̇_max [rad/s], speed_limit_fraction) of the controller: σ's
                target is at most σ_q (``approach_speed.damped_path_speed_scaling``) and s at
                most s_q (``self_motion_speed_scale``); None: neither capped.
        Returns (``GovernorState``, ẋ_d [m/s], ẍ_d [m/s²], the sub-task for the controller:
        g ← s g and ġ ← s ġ + ṡ g when s is not at rest at 1, else ``subtask`` as given,
        None for the force objective: the controller's kernel evaluates the same g). The
        arrays are the governor's work arrays, overwritten by the next cycle — or x′ and x″
        themselves while σ and s rest at 1 with targets of 1 (no kernel call: the same
        numbers).
        """
        path, self_motion = self.path, self.self_motion
        joint_speed_scaling = 1.0 if joint_speed_limit is None else damped_path_speed_scaling(
            state.J, damping.sigma_threshold, damping.lambda_max, x_prime, *joint_speed_limit)
        if table is None:
            self._constrained = False
            path_target, self_target, reason = self._status_targets(status) or (1.0, 1.0, FAR)
            path_target = min(path_target, joint_speed_scaling)
            if (path_target == self_target == path.value == self_motion.value == 1.0
                    and path.rate == self_motion.rate == 0.0):   # at rest at full speed
                return (GovernorState(1.0, 0.0, path_time, 1.0, 0.0, 1.0, reason), x_prime,
                        x_second, subtask)
        n = state.values.shape[1]
        cycle = self._cycle
        if cycle is None or cycle.shape[0] != cycle_size(n):
            cycle = self._cycle = np.zeros(cycle_size(n))
            self._idle_table = ConstraintTable(n)
        cycle[V_SIGMA], cycle[V_SIGMA_RATE], cycle[V_DT] = path.value, path.rate, dt
        cycle[V_SCALE], cycle[V_SCALE_RATE] = self_motion.value, self_motion.rate
        cycle[V_JOINT_SCALING] = joint_speed_scaling
        if table is None:            # (FAR: a fresh person, but no arm point within pfl_distance)
            cycle[V_PATH_TARGET], cycle[V_SELF_TARGET] = path_target, self_target
        else:
            self._ceiling, reason = None, LIMITED
        gain, u, u_rate = 0.0, _NO_VECTOR, _NO_VECTOR
        if subtask is not None:
            kind = SUBTASK_GIVEN
            cycle[V_VALUE] = subtask[0]
            cycle[V_G:V_G + n], cycle[V_G + n:] = subtask[1], subtask[2]
        elif force_objective is not None:
            kind = SUBTASK_FORCE_MEASURE
            gain, u, u_rate = force_objective
            u, u_rate = kernel_vector(u, 3, "force direction u"), kernel_vector(u_rate, 3, "u_rate")
        else:
            kind = SUBTASK_NONE
        key = self._settings_key
        if (key is None or key[0] is not self.settings or key[1] is not damping or key[2] != gain
                or key[3] is not joint_speed_limit):
            self._settings_values = self._pack_settings(damping, gain, n, joint_speed_limit)
            self._settings_key = (self.settings, damping, gain, joint_speed_limit)
        rows = table if table is not None else self._idle_table
        if table is not None and not self._constrained:
            table.rows[:, C_KEY] = 0.0     # a from before a gap: no rate (``path_speed_rate``)
        self._constrained = table is not None
        scaled = governed_cycle(state.values, u, u_rate, self._settings_values, kind, rows.contacts,
                                rows.rows, table is not None, kernel_vector(x_prime, 3, "x_prime"),
                                kernel_vector(x_second, 3, "x_second"), cycle)
        sigma = path.value                               # this cycle's (the kernel's input)
        (sigma_next, sigma_rate, s_next, s_rate, _, path_target, _, predicted, budget,
         value, s) = cycle[:V_JOINT_SCALING].tolist()            # s: the scale applied (the strict cap)
        path.value, path.rate = sigma_next, sigma_rate
        self_motion.value, self_motion.rate = s_next, s_rate
        if scaled:
            subtask = (value, cycle[V_G:V_G + n], cycle[V_G + n:])
        if table is not None and table.rows[0, C_DISTANCE] > self.settings.pfl_distance:
            reason, predicted, budget = FAR, math.nan, math.nan   # acting before the zone
        return (GovernorState(sigma, sigma_rate, path_time, s, s_rate, path_target, reason,
                              predicted, budget),
                cycle[V_XD:V_XD + 3], cycle[V_XDD:V_XDD + 3], subtask)

    def _pack_settings(self, damping, gain: float, n: int, joint_speed_limit) -> np.ndarray:
        """``governed_cycle``'s settings (K_*) from the governor's, the damping and ±k."""
        velocity_limit, fraction = joint_speed_limit if joint_speed_limit is not None else ((), 0.0)
        values = np.zeros(K_VELOCITY_LIMIT + n)
        values[K_SPEED_FRACTION], values[K_VELOCITY_LIMIT:K_VELOCITY_LIMIT + len(velocity_limit)] = fraction, velocity_limit
        values[K_SIGNED_GAIN] = gain
        values[K_SIGMA_THRESHOLD], values[K_LAMBDA_MAX] = damping.sigma_threshold, damping.lambda_max
        values[K_SAFETY_FACTOR] = self.settings.safety_factor
        values[K_PFL_DISTANCE] = self.settings.pfl_distance
        values[K_RATE_LIMIT], values[K_ACCELERATION_LIMIT] = (self.path.rate_limit,
                                                              self.path.acceleration_limit)
        values[K_ENTRY_TIME] = entry_time(self.path.rate_limit, self.path.acceleration_limit)
        return values


def _constraint_rows(constraints) -> np.ndarray:
    """``ConstraintTable`` rows of ``SpeedGovernor.targets``' (contact, a, b[, ȧ, ḃ[, −ḋ[, r]]])."""
    rows = np.zeros((len(constraints), COLUMNS))
    for i, (contact, a, b, *rates) in enumerate(constraints):
        rows[i, :C_SELF_MOTION_SPEED + 1] = (1.0, 0.0, contact.distance, contact.permissible_speed, a, b)
        rows[i, C_PATH_SPEED_RATE:C_SELF_MOTION_SPEED_RATE + 1] = rates[:2] or (0.0, 0.0)
        rows[i, C_CLOSING] = rates[2] if len(rates) > 2 else 0.0
        rows[i, C_MEASURED] = rates[3] if len(rates) > 3 else 0.0
    return rows


_NO_VECTOR = np.zeros(3)   # u, u̇ when the kernel evaluates no force objective

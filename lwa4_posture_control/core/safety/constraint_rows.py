"""The governor's constraint rows of one cycle, packed in one compiled call
(``ControlSession._governor_constraints``; governor.py, "Acting before the zone").

Each row the session refreshes is one arm–person pair from the distances of the monitor's last
``evaluate``: a link's closest pair to a body point (``ContactMonitor.pair_contact``'s choice)
or a body point's closest pair (``ContactMonitor.body_contact``'s). ``pack_rows`` computes for
every such row, in one call:

1. the pair's contact values, by the monitor's own ``contact_kernel`` (the numbers
   ``pair_contact`` packs, v_max/κ within the controller-aware distance included), without
   the force factor at v_c (``predicted_force_controlled``), which no row reads: the governor
   reads v_max, and the limit factor is the same to the last bit;
2. whether the pair may bind (``may_bind``): d ≤ pfl_distance, or d ≤ ``acting_distance`` for
   the fastest approach its point can have within the joint speed limits, or at the current
   joint speeds where higher: v₁ = Σ_i |(J_cᵀu_c)_i|·max(q̇_max,i, |q̇_i|) [m/s];
3. the row: if it may bind, the contact is copied into the table and the row is a fresh
   constraint (``ConstraintTable.refresh``), else the row is inactive and keeps its old
   values (``ConstraintTable.keep(row, False)``).

Rows not refreshed this cycle get the activity the session kept for them (``kept``), as
``ConstraintTable.keep`` sets it, and row 0 is the closest pair, always fresh. The Python side
(``ConstraintRows``) only picks the pairs and hands Pinocchio's and coal's results over in
preallocated arrays: Pinocchio's world-frame joint Jacobians whole (views), per joint its
placement and spatial velocity (once per state), from which ``joint_jacobians_into`` forms what
``getJointJacobian`` and ``getJointJacobianTimeVariation`` would return, bit for bit (same
operations, same order; tested), and per row the pair's points, normal and signed distance.
Not a certified safety function: an estimate in simulation.
"""

from __future__ import annotations

import numpy as np

from .contact import P_DIRECTION, P_DISTANCE, P_JACOBIAN, contact_kernel
from .governor import C_ACTIVE, C_FRESH, acting_distance
from ..numerics.jit import jit
from ..robot.joint_jacobians import joint_jacobians_into
from ..robot.model import M_ROW

# columns of ``ConstraintRows.requests``: table row, link index, body index, Pinocchio joint, region
R_ROW, R_LINK, R_BODY, R_JOINT, R_REGION = range(5)
# rows of ``ConstraintRows.geometry[k]``: contact point, body point, coal's normal (world
# frame [m]), then the signed distance [m] in column 0
G_CONTACT_POINT, G_BODY_POINT, G_NORMAL, G_SIGNED = range(4)
# rows of ``ConstraintRows.joints[joint]``: the joint's origin p [m], rotation R (3 rows) and
# spatial velocity (v [m/s], ω [rad/s]) in the world frame, Pinocchio's ``oMi`` and ``ov``
J_TRANSLATION, J_ROTATION, J_LINEAR, J_ANGULAR = 0, 1, 4, 5


@jit
def fastest_approach(packed, velocity_limit, qd):
    """v₁ = Σ_i |(J_cᵀu_c)_i|·max(q̇_max,i, |q̇_i|) [m/s] of a packed contact (contact.py)."""
    n = qd.shape[0]
    total = 0.0
    for j in range(n):
        w = 0.0
        for c in range(3):
            w += packed[P_DIRECTION + c] * packed[P_JACOBIAN + c * n + j]
        total += abs(w) * max(velocity_limit[j], abs(qd[j]))
    return total


@jit
def may_bind(packed, velocity_limit, qd, pfl_distance, margin_time):
    """Whether a packed contact is within pfl_distance [m], or within the ``acting_distance``
    of its fastest approach (``fastest_approach``) with ``margin_time`` = entry_time + dt [s]."""
    distance = packed[P_DISTANCE]
    if distance <= pfl_distance:
        return True
    return distance <= acting_distance(pfl_distance, fastest_approach(packed, velocity_limit, qd),
                                       0.0, margin_time)


@jit
def pack_rows(closest, kept, requests, count, geometry, J, dJ, support, joints, centres, state,
              base, regions, gravity, effort, controlled, mass_rate, tip_acceleration,
              velocity_limit, pfl_distance, margin_time, scratch, contacts, rows, within):
    """The table's rows of one cycle (module docstring): row 0 ← ``closest`` (packed), rows
    not refreshed ← activity ``kept``, the first ``count`` ``requests`` packed by
    ``contact_kernel`` and kept where they may bind (``within[k]``). J, dJ: Pinocchio's
    world-frame joint Jacobians of the state; ``joints[joint]``: its joint's p, R rows and
    spatial velocity (v, ω) (``ConstraintRows``)."""
    n = state.shape[1]
    qd = state[M_ROW + 2 * n + 2]
    J6, J6dot, placement = np.empty((6, n)), np.empty((6, n)), np.empty((4, 4))
    for i in range(rows.shape[0]):
        rows[i, C_ACTIVE], rows[i, C_FRESH] = kept[i], 0.0
    contacts[0, :] = closest
    rows[0, C_ACTIVE] = rows[0, C_FRESH] = 1.0
    for k in range(count):
        row, joint = requests[k, R_ROW], requests[k, R_JOINT]
        frame = joints[joint]
        joint_jacobians_into(J, dJ, support[joint], frame[J_TRANSLATION], frame[J_ROTATION:J_ROTATION + 3],
                             frame[J_LINEAR], frame[J_ANGULAR], J6, J6dot, placement)
        contact_kernel(J6, J6dot, placement, geometry[k, G_CONTACT_POINT], geometry[k, G_BODY_POINT],
                       centres[requests[k, R_BODY]], geometry[k, G_NORMAL], state, base, regions,
                       requests[k, R_REGION], requests[k, R_LINK], requests[k, R_BODY], joint,
                       geometry[k, G_SIGNED, 0], gravity, effort, controlled, mass_rate,
                       tip_acceleration, False, scratch)
        bound = may_bind(scratch, velocity_limit, qd, pfl_distance, margin_time)
        within[k] = bound
        if bound:
            contacts[row, :] = scratch
            rows[row, C_ACTIVE] = rows[row, C_FRESH] = 1.0
        else:
            rows[row, C_ACTIVE] = rows[row, C_FRESH] = 0.0


class ConstraintRows:
    """The pairs one cycle refreshes (``request``) and their packing (``pack``) for a
    ``ConstraintTable`` of ``size`` rows; reads the monitor's geometry of its last ``evaluate``.

    Pinocchio's and coal's results are read through objects that stay bound to the monitor's
    data (numpy views of ``data.J``, ``data.dJ``, ``oMi`` and ``ov``; the pairs' distance
    results), taken again when the monitor rebuilds its geometry."""

    def __init__(self, monitor, size: int):
        joints = monitor.model.model.njoints
        self.monitor, self.size = monitor, size
        self.requests = np.zeros((size, R_REGION + 1), dtype=np.int64)
        self.geometry = np.zeros((size, G_SIGNED + 1, 3))
        self.kept = np.zeros(size)
        self.within = np.zeros(size, dtype=np.bool_)
        self.count = 0
        self.joints = np.zeros((joints, J_ANGULAR + 1, 3))
        self._scratch = np.zeros(monitor._packed_size)
        # the monitor's views of its Pinocchio data, filled by each ``evaluate`` (joint_jacobians.py)
        (self._J, self._dJ), self._frames = monitor._jacobians, monitor._joint_frames
        self._support = monitor._support
        self._joints_of = None          # the state whose joint rows are filled, and which
        self._filled = [False] * joints
        self._geometry_data = self._results = None

    def begin(self) -> None:
        """A new cycle: no requests yet."""
        self.count = 0
        geometry_data = self.monitor._geometry_data
        if geometry_data is not self._geometry_data:     # the person's geometry was rebuilt
            self._geometry_data, self._results = geometry_data, self.monitor._results

    def request(self, state, row: int, pair: int) -> int:
        """Pack ``pair`` into table row ``row`` this cycle; returns its request index."""
        monitor, k = self.monitor, self.count
        arm, body = monitor._pairs[pair]
        joint = monitor._object_joint[arm]
        if self._joints_of is not state:
            self._joints_of = state
            self._filled = [False] * len(self._filled)
        if not self._filled[joint]:
            translation, rotation, linear, angular = self._frames[joint]
            frame = self.joints[joint]
            frame[J_TRANSLATION] = translation
            frame[J_ROTATION:J_ROTATION + 3] = rotation
            frame[J_LINEAR], frame[J_ANGULAR] = linear, angular
            self._filled[joint] = True
        result = self._results[pair]
        geometry = self.geometry[k]
        geometry[G_CONTACT_POINT] = result.getNearestPoint1()
        geometry[G_BODY_POINT] = result.getNearestPoint2()
        geometry[G_NORMAL] = result.normal
        geometry[G_SIGNED, 0] = result.min_distance
        self.requests[k] = (row, monitor._object_link[arm], body, joint, monitor._region_indices[body])
        self.count = k + 1
        return k

    def pack(self, state, closest, table, pfl_distance: float, margin_time: float) -> np.ndarray:
        """Fill ``table`` (``pack_rows``); returns ``within`` (may bind, per request)."""
        monitor = self.monitor
        if self.count:
            monitor.state_terms(state, float(self.geometry[:self.count, G_SIGNED, 0].min()))
        pack_rows(closest.packed, self.kept, self.requests, self.count, self.geometry, self._J,
                  self._dJ, self._support, self.joints, monitor._world_centres, state.values,
                  monitor._base, monitor._regions, monitor._gravity, monitor._effort,
                  monitor._controlled, monitor._mass_rate, monitor.tip_acceleration,
                  monitor.model.limits.velocity,
                  pfl_distance, margin_time,
                  self._scratch, table.contacts, table.rows, self.within)
        return self.within

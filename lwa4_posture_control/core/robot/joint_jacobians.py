"""Pinocchio's joint Jacobians in ``LOCAL_WORLD_ALIGNED`` formed in a kernel from its
world-frame results, for callers that need them for several joints per state without one
Python call each (contact.py, constraint_rows.py).

After ``computeJointJacobiansTimeVariation`` Pinocchio's data holds the world-frame joint
Jacobians J and J̇ (``data.J``, ``data.dJ``, 6×n), each joint's placement ``oMi`` (p, R) and
spatial velocity ``ov`` (v, ω). ``joint_frames`` returns numpy views of p, R, v, ω that stay
bound to the data (they read each new state's values), and ``joint_jacobians_into`` forms
from them what ``getJointJacobian`` and ``getJointJacobianTimeVariation`` return, with
Pinocchio's own operations in its order (jacobian.hxx), so bit for bit (tested):

    J_v ← J_v − p × J_ω,   J̇_v ← (J̇_v − p × J̇_ω) − (v + ω × p) × J_ω,

columns outside the joint's support zero.
"""

from __future__ import annotations

import numpy as np

from ..numerics.jit import jit


def support_rows(pin_model) -> np.ndarray:
    """support[joint id, j] = 1 where joint j moves the link of that joint (njoints × n)."""
    support = np.zeros((pin_model.njoints, pin_model.nv))
    for joint in range(1, pin_model.njoints):
        for ancestor in pin_model.supports[joint]:
            if ancestor > 0:
                support[joint, pin_model.idx_vs[ancestor]] = 1.0
    return support


def joint_frames(data) -> list:
    """Per joint id, views (p [m], R, v [m/s], ω [rad/s]) into Pinocchio ``data``'s ``oMi``
    and ``ov``, valid as long as ``data`` lives."""
    return [(data.oMi[j].translation, data.oMi[j].rotation, data.ov[j].linear, data.ov[j].angular)
            for j in range(len(data.oMi))]


@jit
def joint_jacobians_into(J, dJ, support, translation, rotation, velocity_linear, velocity_angular,
                         J6, J6dot, placement):
    """J6 and J6dot (6×n [m/rad], [m/(rad·s)]): Pinocchio's ``getJointJacobian`` and
    ``getJointJacobianTimeVariation`` (LOCAL_WORLD_ALIGNED) of the joint whose ``support`` row,
    p, R, v and ω are given (module docstring), from the world-frame J and J̇; placement (4×4):
    its ``oMi.homogeneous``."""
    n = J.shape[1]
    moving = np.empty(3)                     # v + ω × p: the velocity of the joint's origin
    for c in range(3):
        c1, c2 = (c + 1) % 3, (c + 2) % 3
        moving[c] = velocity_linear[c] + (velocity_angular[c1] * translation[c2]
                                          - velocity_angular[c2] * translation[c1])
    for j in range(n):
        if support[j] == 0.0:
            for c in range(6):
                J6[c, j] = J6dot[c, j] = 0.0
            continue
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            J6[c, j] = J[c, j] - (translation[c1] * J[3 + c2, j] - translation[c2] * J[3 + c1, j])
            J6[3 + c, j] = J[3 + c, j]
            J6dot[c, j] = ((dJ[c, j] - (translation[c1] * dJ[3 + c2, j] - translation[c2] * dJ[3 + c1, j]))
                           - (moving[c1] * J[3 + c2, j] - moving[c2] * J[3 + c1, j]))
            J6dot[3 + c, j] = dJ[3 + c, j]
    for r in range(3):
        for c in range(3):
            placement[r, c] = rotation[r, c]
        placement[r, 3] = translation[r]
        placement[3, r] = 0.0
    placement[3, 3] = 1.0

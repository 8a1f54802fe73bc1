"""The arm in MuJoCo, built from the same URDF as the Pinocchio model, with one body part to
hit (DESIGN.md "Validation against simulated collisions").

``build_collision_model(urdf, …)`` compiles a fresh ``mujoco.MjSpec`` of the URDF per
collision (a spec is not reused: its compile mutates it) with
    - MuJoCo's own contacts and joint limits off (the body part's force is ours, and a joint
      limit would be a second, unmodelled contact), gravity on or off;
    - the body part: a body of mass m_H [kg] at the first-touch point on one slide joint
      along the contact normal n (``body="slide"``), a free 6-DoF body (``"free"``) or
      welded to the world (``"welded"``, a clamped body part), its centre of mass
      ``BODY_DEPTH`` behind the surface; its contact spring k is applied by the caller at
      each step (``collision.py``), not by MuJoCo's soft contact (whose constraint
      stiffness is scaled by the reduced mass, which would make the comparison circular);
    - optional joint armature [kg·m²] and viscous damping [N·m·s/rad] (stress cases: in the
      simulation, not in the predictor).
``spec.compiler.discardvisual = False``: with True, mujoco 3.x drops the URDF's geoms that
have no contact, and the arm's inertias must not depend on that.

``mass_matrix``, ``point_jacobian`` and ``reflected_mass`` read MuJoCo's own M (``mj_fullM``)
and Jacobian (``mj_jac``) for the cross-check against Pinocchio (``cross_check``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InvalidInput

BODY_NAME = "body_part"
BODY_JOINT = "body_part_joint"
BODY_KINDS = ("slide", "free", "welded")
#: m between the touched surface and the body part's centre of mass (along −n, inside it)
BODY_DEPTH = 0.05


def build_collision_model(urdf_path, *, contact_point, normal, body_mass: float,
                          timestep: float, gravity: bool = False, body: str = "slide",
                          armature: float = 0.0, joint_damping: float = 0.0) -> mujoco.MjModel:
    """The arm of ``urdf_path`` plus the body part touching ``contact_point`` [m, world] with
    unit normal ``normal`` (arm → body); physics step ``timestep`` [s] (semi-implicit Euler,
    the integrator that ``mj_step1``/``mj_step2`` run)."""
    if body not in BODY_KINDS:
        raise InvalidInput(f"body part kind must be one of {', '.join(BODY_KINDS)}, got {body!r}")
    if not (math.isfinite(timestep) and timestep > 0.0):
        raise InvalidInput(f"physics step must be > 0 s, got {timestep!r}")
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    spec = mujoco.MjSpec.from_file(str(urdf_path))
    spec.compiler.discardvisual = False
    spec.option.timestep = float(timestep)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(
        mujoco.mjtDisableBit.mjDSBL_LIMIT)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    for joint in spec.joints:
        joint.armature = float(armature)
        joint.damping = [float(joint_damping), 0.0, 0.0]   # mujoco 4: (linear, higher orders)
    part = spec.worldbody.add_body(name=BODY_NAME, pos=list(np.asarray(contact_point, float)))
    part.explicitinertial = True
    part.mass = float(body_mass)
    part.ipos = list(n * BODY_DEPTH)       # the centre of mass behind the touched surface
    inertia = 0.4 * float(body_mass) * BODY_DEPTH ** 2   # a solid sphere of radius BODY_DEPTH
    part.inertia = [inertia] * 3
    part.gravcomp = 1.0                    # the person holds the body part up
    part.fuse = False                      # a welded part stays a body (not fused into the world)
    if body == "slide":
        part.add_joint(name=BODY_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(n))
    elif body == "free":
        part.add_freejoint(name=BODY_JOINT)
    return spec.compile()


def mass_matrix(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> np.ndarray:
    """The arm's joint-space inertia M [kg·m²] (the first n DoF) at ``data``'s state."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full[:n, :n]


def point_jacobian(model: mujoco.MjModel, data: mujoco.MjData, body_id: int, point,
                   n: int) -> np.ndarray:
    """3×n translational Jacobian [m/rad] of the world point ``point`` [m] fixed in body
    ``body_id`` (after ``mj_forward``)."""
    jac = np.zeros((3, model.nv))
    mujoco.mj_jac(model, data, jac, None, np.asarray(point, dtype=float), int(body_id))
    return jac[:, :n]


def reflected_mass(model, data, body_id: int, point, normal, n: int) -> float:
    """m_R = 1/(nᵀ J M⁻¹ Jᵀ n) [kg] from MuJoCo's M and Jacobian (∞ if it cannot move along n)."""
    w = point_jacobian(model, data, body_id, point, n).T @ np.asarray(normal, dtype=float)
    inverse = float(w @ np.linalg.solve(mass_matrix(model, data, n), w))
    return 1.0 / inverse if inverse > 1e-12 else math.inf


def body_point(model, data, body_id: int, local_point) -> np.ndarray:
    """World position [m] of ``local_point`` [m] fixed in body ``body_id``."""
    return data.xpos[body_id] + data.xmat[body_id].reshape(3, 3) @ local_point


def cross_check(arm, postures, rng=None) -> dict:
    """Largest relative differences MuJoCo − Pinocchio of M (Frobenius, per posture) and of
    m_R (at a point of each link's joint frame, along a random unit direction) over
    ``postures`` (q [rad] rows), both from ``arm.urdf_path``."""
    rng = np.random.default_rng(0) if rng is None else rng
    model = build_collision_model(arm.urdf_path, contact_point=np.zeros(3), normal=(0, 0, 1),
                                  body_mass=1.0, timestep=1e-3, body="welded")
    data = mujoco.MjData(model)
    pin_model, pin_data = arm.model, arm.model.createData()
    n = arm.n
    worst_M, worst_m_R = 0.0, 0.0
    for q in np.atleast_2d(postures):
        data.qpos[:n] = q
        mujoco.mj_forward(model, data)
        M = mass_matrix(model, data, n)
        M_pin = pin.crba(pin_model, pin_data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        worst_M = max(worst_M, float(np.linalg.norm(M - M_pin) / np.linalg.norm(M_pin)))
        pin.computeJointJacobians(pin_model, pin_data, q)
        M_inv = np.linalg.inv(M_pin)
        for joint_id in range(1, pin_model.njoints):
            name = pin_model.names[joint_id].replace("_joint", "_link")
            local = rng.uniform(-0.1, 0.1, 3)
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            placement = pin_data.oMi[joint_id]
            point = placement.act(local)
            J6 = pin.getJointJacobian(pin_model, pin_data, joint_id, pin.LOCAL_WORLD_ALIGNED)
            r = point - placement.translation
            J = J6[:3] + np.cross(J6[3:].T, r).T          # v_point = v + ω × r
            w = J.T @ direction
            m_R_pin = 1.0 / float(w @ M_inv @ w)
            body_id = model.body(name).id
            m_R = reflected_mass(model, data, body_id, body_point(model, data, body_id, local),
                                 direction, n)
            worst_m_R = max(worst_m_R, abs(m_R - m_R_pin) / m_R_pin)
    return {"mass_matrix_relative": worst_M, "reflected_mass_relative": worst_m_R}

"""MuJoCo's arm (validation/mujoco_model.py), built from the same URDF, against Pinocchio:
joint-space inertia and reflected mass to 1e-9 relative, and the body part as asked for."""

import mujoco
import numpy as np
import pytest

from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.validation.mujoco_model import (BODY_NAME, build_collision_model,
                                                          cross_check)


def test_mass_matrix_and_reflected_mass_match_pinocchio():
    arm = ArmModel()
    rng = np.random.default_rng(7)
    postures = rng.uniform(arm.limits.lower, arm.limits.upper, (12, arm.n))
    check = cross_check(arm, postures, rng)
    assert check["mass_matrix_relative"] <= 1e-9, check
    assert check["reflected_mass_relative"] <= 1e-9, check


@pytest.mark.parametrize("body, extra_dof", [("slide", 1), ("free", 6), ("welded", 0)])
def test_body_part_kinds(body, extra_dof):
    arm = ArmModel()
    model = build_collision_model(arm.urdf_path, contact_point=(0.3, 0.0, 0.5), normal=(0, 0, 2),
                                  body_mass=40.0, timestep=1e-4, body=body, armature=0.1,
                                  joint_damping=2.0)
    assert model.nv == arm.n + extra_dof
    assert model.body(BODY_NAME).mass[0] == pytest.approx(40.0)
    assert np.allclose(model.dof_armature[:arm.n], 0.1) and np.allclose(model.dof_damping[:arm.n], 2.0)
    assert model.opt.timestep == 1e-4 and not model.opt.gravity.any()
    if body == "slide":
        assert np.allclose(model.jnt_axis[-1], (0, 0, 1))
    # no MuJoCo contact and no joint limit takes part: the contact force is the caller's
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_LIMIT

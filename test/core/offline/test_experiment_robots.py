"""The paper experiment per arm (config/robots/*.yaml), and the LWA4D through its robot file
bit for bit equal to the package's default path (ArmModel() and preset() without a robot)."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.app import cli
from lwa4_posture_control.core.offline.experiment import PAPER_OBJECTIVES, preset, run_experiment
from lwa4_posture_control.core.robot.description import load_robot, package_share
from lwa4_posture_control.core.robot.model import ArmModel


def _robot(name):
    if name != "lwa4d" and package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    return load_robot(name)


def _assert_same_log(a: dict, b: dict):
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize("person", [None, (0.0, -0.5, 0.6)])
def test_the_lwa4d_file_reproduces_the_default_path_bit_for_bit(person):
    robot = load_robot("lwa4d")
    today = run_experiment(preset("default", duration=0.4, human=person), ArmModel())
    with_file = run_experiment(preset("default", robot, duration=0.4, human=person),
                               robot.build_model())
    _assert_same_log(today, with_file)
    assert (str(with_file["robot"]), str(with_file["base_frame"]), str(with_file["tip_frame"])) == (
        "lwa4d", "arm_base_link", "arm_ee_link")


def test_lwa4_experiment_robot_lwa4d_writes_the_default_paths_log(tmp_path):
    assert cli.main(["experiment", "--robot", "lwa4d", "--duration", "0.3", "--objective",
                     "maximize_force", "--out", str(tmp_path)]) == 0
    written = dict(np.load(tmp_path / "maximize_force" / "log.npz"))
    config = preset("default", duration=0.3)
    config = replace(config, controller=config.controller.with_changes(objective="maximize_force"))
    today = run_experiment(config, ArmModel())
    _assert_same_log(today, written)


def _force_measure(robot, q, u):
    """uᵀJJᵀu at q from the whole URDF (locked joints set by hand), independently of ArmModel."""
    full = pin.buildModelFromUrdf(str(robot.model_file))
    data = full.createData()
    q_full = pin.neutral(full)
    for joint, value in list(zip(robot.joints, q)) + list(robot.locked_joints.items()):
        q_full[full.joints[full.getJointId(joint)].idx_q] = value
    pin.computeJointJacobians(full, data, q_full)
    pin.framesForwardKinematics(full, data, q_full)
    J = pin.getFrameJacobian(full, data, full.getFrameId(robot.tip_frame),
                             pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    J = J[:, [full.joints[full.getJointId(j)].idx_v for j in robot.joints]]
    R = data.oMf[full.getFrameId(robot.base_frame)].rotation
    w = J.T @ (R @ u)
    return float(w @ w)


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_the_paper_claim_holds_on_the_arm(name):
    """Default preset, 6 s: the tip tracks to ≤ 0.01 mm after 2 s, and uᵀJJᵀu of the
    minimising run is above the maximising run's at every sample after 5 s."""
    robot = _robot(name)
    model = robot.build_model()
    config = preset("default", robot, duration=6.0)
    logs = {}
    for objective in PAPER_OBJECTIVES:
        cfg = replace(config, controller=config.controller.with_changes(objective=objective))
        logs[objective] = log = run_experiment(cfg, model)
        after = log["t"] >= 2.0
        error = np.linalg.norm(log["x"] - log["x_desired"], axis=1)
        assert error[after].max() <= 1e-5, (objective, error[after].max())
        assert np.max(np.abs(log["qd"]) / model.limits.velocity) < 1.0
        assert str(log["robot"]) == name and str(log["tip_frame"]) == robot.tip_frame
        # the logged measure is uᵀJJᵀu of the logged posture (checked at the last sample)
        assert log["force_measure"][-1] == pytest.approx(
            _force_measure(robot, log["q"][-1], log["u"][-1]), rel=1e-9)
        assert np.ptp(log["x_desired"], axis=0).max() > 0.05     # the path really moved
    a, b = logs["minimize_force"], logs["maximize_force"]
    late = a["t"] >= 5.0
    np.testing.assert_array_equal(a["t"], b["t"])
    assert np.all(a["force_measure"][late] > b["force_measure"][late])

"""Robot description files (core/robot/description.py): the packaged arms load, the LWA4D's
file holds exactly the package's defaults, and each bad file is refused with its one line
(exit 2 from the CLI)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from lwa4_posture_control import resources
from lwa4_posture_control.app import cli
from lwa4_posture_control.core.control.config import default_controller_parameters, load_ros_parameters
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot import description as robot_description
from lwa4_posture_control.core.robot.description import (RobotDescriptionError, from_urdf,
                                                         load_robot, package_share)
from lwa4_posture_control.core.robot.model import ArmModel

ROBOTS = ("lwa4d", "panda", "ur5")


def robot_or_skip(name: str):
    """``load_robot(name)``, skipped with the reason when its models' package is absent."""
    if name != "lwa4d" and package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    return load_robot(name)


def test_the_lwa4d_file_holds_the_package_defaults():
    robot = load_robot("lwa4d")
    sim = load_ros_parameters(resources.config_path("sim_arm.yaml"), "sim_arm")
    controller = default_controller_parameters()
    person = load_ros_parameters(resources.config_path("human_publisher.yaml"), "human_publisher")
    model = ArmModel()
    assert robot.model_file == resources.urdf_path()
    assert (robot.base_frame, robot.tip_frame) == (model.base_frame, model.tip_frame)
    assert list(robot.joints) == sim["joints"] == controller["joints"] == model.joint_names
    assert robot.q0 == PAPER_Q0
    assert list(robot.q0) == sim["initial_positions"]
    assert robot.locked_joints == {} and robot.limit_overrides == {} and robot.collision_links is None
    assert list(robot.scene.default_direction) == controller["default_direction"]
    assert list(robot.scene.path_amplitudes) == controller["trajectory.amplitudes"]
    assert list(robot.scene.approach_point) == person["approach_point"]
    assert list(robot.scene.person_center) == person["center"]
    assert list(robot.scene.person_radii) == person["radii"]
    assert robot.scene.person_height == person["height"]
    assert robot.scene.person_approach_phase == person["approach_phase"]
    assert robot.controller == {}
    assert robot.node_parameters("human_publisher")["frame_id"] == person["frame_id"]


@pytest.mark.parametrize("name", ROBOTS)
def test_the_model_loads_and_matches_the_urdf_with_its_joints_locked(name):
    robot = robot_or_skip(name)
    model = robot.build_model()
    assert model.name == name and model.joint_names == list(robot.joints)
    assert model.n == len(robot.q0) >= 6
    limits = model.limits
    for values in (limits.lower, limits.upper, limits.velocity, limits.effort):
        assert np.isfinite(values).all()
    assert np.all(limits.lower <= robot.q0) and np.all(robot.q0 <= limits.upper)
    # independent: the whole URDF (grippers included) with the locked joints set by hand
    full = pin.buildModelFromUrdf(str(robot.model_file))
    data = full.createData()
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(limits.lower, limits.upper)
        q_full = pin.neutral(full)
        for joint, value in zip(robot.joints, q):
            q_full[full.joints[full.getJointId(joint)].idx_q] = value
        for joint, value in robot.locked_joints.items():
            q_full[full.joints[full.getJointId(joint)].idx_q] = value
        pin.framesForwardKinematics(full, data, q_full)
        base = data.oMf[full.getFrameId(robot.base_frame)]
        tip = base.actInv(data.oMf[full.getFrameId(robot.tip_frame)]).translation
        np.testing.assert_allclose(model.tip_position(q), tip, atol=1e-12)
    if name == "lwa4d":
        np.testing.assert_array_equal(model.tip_position(PAPER_Q0), ArmModel().tip_position(PAPER_Q0))


@pytest.mark.parametrize("name", ROBOTS)
def test_a_recorded_description_reads_back(name):
    robot = robot_or_skip(name)
    again = from_urdf(robot.annotated_urdf())
    assert again is not None
    assert (again.name, again.source, again.model_file, again.joints, again.locked_joints) == (
        robot.name, robot.source, robot.model_file, robot.joints, robot.locked_joints)
    np.testing.assert_allclose(again.q0, robot.q0, rtol=1e-15)
    assert again.controller_parameters() == robot.controller_parameters()
    # the annotation is an XML comment: the text is still the same robot for Pinocchio
    model = pin.buildModelFromXML(robot.annotated_urdf())
    assert model.nq == pin.buildModelFromUrdf(str(robot.model_file)).nq
    assert from_urdf(robot.model_file.read_text()) is None


def test_names_resolve_to_the_packaged_files_and_files_to_themselves(tmp_path):
    assert set(ROBOTS) <= set(robot_description.robot_names())
    assert load_robot("lwa4d", check=False).argument == "lwa4d"
    copy = tmp_path / "my_arm.yaml"
    doc = yaml.safe_load(resources.config_path("robots/lwa4d.yaml").read_text())
    doc["model"] = {"file": str(resources.urdf_path())}
    copy.write_text(yaml.safe_dump(doc))
    robot = load_robot(str(copy))
    assert robot.argument == str(copy.resolve())
    np.testing.assert_array_equal(robot.build_model().tip_position(PAPER_Q0),
                                  ArmModel().tip_position(PAPER_Q0))


# --- refusals: each one line, exit 2 from the CLI ----------------------------------------

def _lwa4d_doc(**changes) -> dict:
    doc = yaml.safe_load(resources.config_path("robots/lwa4d.yaml").read_text())
    doc["model"] = {"file": str(resources.urdf_path())}
    doc.update(changes)
    return doc


def _urdf_with(tmp_path: Path, old: str, new: str) -> str:
    text = resources.urdf_path().read_text()
    assert old in text
    path = tmp_path / "changed.urdf"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def _joint_line(name: str) -> str:
    return f'<joint name="{name}" type="revolute">'


JOINTS = [f"arm_{i}_joint" for i in range(1, 8)]
REFUSALS = {
    "non-finite limit": (lambda tmp: _lwa4d_doc(limit_overrides={
        "arm_3_joint": {"velocity": float("inf"), "source": "a test"}}),
        "joint arm_3_joint has velocity limit inf"),
    "unknown joint": (lambda tmp: _lwa4d_doc(joints=JOINTS[:6] + ["arm_8_joint"]),
                      "unknown joint 'arm_8_joint'"),
    "non-revolute controlled joint": (lambda tmp: _lwa4d_doc(model={"file": _urdf_with(
        tmp, _joint_line("arm_7_joint"), '<joint name="arm_7_joint" type="prismatic">')}),
        "controlled joint 'arm_7_joint' is JointModelP"),
    "q0 outside the limits": (lambda tmp: _lwa4d_doc(q0_deg=[0, -25, 0, -35, 0, -130, 0]),
                              "q0 outside the joint limits: arm_6_joint -130 deg"),
    "base not fixed to the world": (lambda tmp: _lwa4d_doc(base_frame="arm_2_link"),
                                    "base frame 'arm_2_link' must be fixed to the world"),
    "joint neither controlled nor locked": (
        lambda tmp: _lwa4d_doc(joints=JOINTS[:6], q0_deg=[0] * 6),
                                            "joints arm_7_joint are neither in joints nor in "
                                            "locked_joints"),
    "joints out of kinematic order": (lambda tmp: _lwa4d_doc(joints=JOINTS[1:] + JOINTS[:1]),
                                      "joints must be listed in the model's kinematic order"),
    "limit override without a source": (lambda tmp: _lwa4d_doc(limit_overrides={
        "arm_1_joint": {"velocity": 1.0}}), "limit_overrides.arm_1_joint needs a source"),
    "unknown key": (lambda tmp: _lwa4d_doc(gripper="none"), "unknown keys ['gripper']"),
    "missing model file": (lambda tmp: _lwa4d_doc(model={"file": "nowhere.urdf"}),
                           "model file not found"),
    "bad controller gain": (lambda tmp: _lwa4d_doc(controller={"kp": -1.0}),
                            "controller: parameter kp must be a finite number > 0"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_a_bad_robot_file_is_refused_with_one_line_and_exit_2(case, tmp_path, capsys):
    make, expected = REFUSALS[case]
    path = tmp_path / "bad_robot.yaml"
    path.write_text(yaml.safe_dump(make(tmp_path)))
    if case != "bad controller gain":   # checked where the controller settings are built
        with pytest.raises(RobotDescriptionError, match=None) as error:
            load_robot(str(path))
        assert expected in str(error.value)
    capsys.readouterr()
    code = cli.main(["experiment", "--robot", str(path), "--duration", "0.01",
                     "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("lwa4 experiment: error: "), err
    assert expected in err[0], err[0]
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_an_absent_model_package_says_how_to_install_it(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(robot_description, "package_share", lambda package: None)
    with pytest.raises(RobotDescriptionError) as error:
        load_robot("panda")
    assert str(error.value) == ("robot panda needs the package example-robot-data, which is not "
                                "installed: pip install .[robots]")
    assert cli.main(["experiment", "--robot", "panda", "--out", str(tmp_path / "out")]) == 2
    assert "pip install .[robots]" in capsys.readouterr().err


def test_an_unknown_robot_name_lists_the_packaged_ones(capsys, tmp_path):
    assert cli.main(["experiment", "--robot", "nope", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("lwa4 experiment: error: unknown robot 'nope'; accepted: "
                   f"{', '.join(robot_description.robot_names())} or a robot description file (.yaml)")

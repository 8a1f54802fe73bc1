"""The node parameters ``lwa4 demo --robot`` passes (app/robot_parameters.py): a ROS 2
parameter file that reads back as each node's ``RobotDescription.node_parameters``, and the
live view's layout in the robot's base frame."""

import json

import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.app.robot_parameters import (NODES_WITH_ROBOT_PARAMETERS,
                                                       foxglove_layout, parameter_files,
                                                       write_parameter_file)
from lwa4_posture_control.core.control.config import load_ros_parameters
from lwa4_posture_control.core.robot.description import load_robot, package_share


def test_the_default_robot_needs_no_file(tmp_path):
    assert parameter_files(load_robot("lwa4d"), tmp_path) == ()
    assert list(tmp_path.iterdir()) == []
    assert foxglove_layout(load_robot("lwa4d"), tmp_path) == resources.config_path("foxglove_layout.json")


@pytest.mark.parametrize("name", ["lwa4d", "ur5"])
def test_the_file_reads_back_as_each_nodes_parameters(name, tmp_path):
    if name != "lwa4d" and package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    robot = load_robot(name)
    path = write_parameter_file(robot, tmp_path / "robot.yaml")
    for node in NODES_WITH_ROBOT_PARAMETERS:
        assert load_ros_parameters(path, node) == robot.node_parameters(node), node
    controller = load_ros_parameters(path, "posture_controller")
    assert controller["trajectory.amplitudes"] == list(robot.scene.path_amplitudes)
    assert load_ros_parameters(path, "sim_arm")["initial_positions"] == list(robot.q0)
    assert load_ros_parameters(path, "human_publisher")["frame_id"] == robot.base_frame


def test_the_layout_follows_the_base_frame(tmp_path):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    layout = foxglove_layout(load_robot("panda"), tmp_path)
    text = layout.read_text()
    packaged = resources.config_path("foxglove_layout.json").read_text()
    assert "arm_base_link" in packaged and "arm_base_link" not in text and "panda_link0" in text
    assert json.loads(text) == json.loads(packaged.replace("arm_base_link", "panda_link0"))


def test_the_lwa4d_governor_scenario_is_refused_for_another_arm(tmp_path, capsys):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    from lwa4_posture_control.app import cli
    assert cli.main(["demo", "--robot", "panda", "--governor-scenario",
                     "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lwa4 demo: error: --governor-scenario is the "
                                               "LWA4D's scenario"), err
    assert not (tmp_path / "out").exists()      # refused before anything started

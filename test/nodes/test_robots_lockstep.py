"""Another arm over DDS: sim_arm + posture_controller in lockstep with the robot's node
parameters (the file ``lwa4 demo --robot`` passes, app/robot_parameters.py) reproduce the
offline runner on that arm (core.offline.experiment.run_experiment with preset(robot))."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import check_startup_errors  # noqa: E402
from test_closed_loop import _lockstep_run  # noqa: E402

from lwa4_posture_control.app.robot_parameters import write_parameter_file  # noqa: E402
from lwa4_posture_control.core.offline.experiment import preset, run_experiment  # noqa: E402
from lwa4_posture_control.core.robot.description import load_robot, package_share  # noqa: E402

DURATION = 0.5  # simulated s
#: the nodes import this checkout's package (a worktree beside an editable install too)
REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_lockstep_over_dds_reproduces_the_offline_runner_on_the_arm(name, tmp_path):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    robot = load_robot(name)
    params = write_parameter_file(robot, tmp_path / "robot.parameters.yaml")
    run = _lockstep_run(tmp_path, name, params, {"PYTHONPATH": str(REPO)}, DURATION)
    offline = run_experiment(preset("default", robot, duration=DURATION), robot.build_model())
    assert run["q"].shape == offline["q"].shape == (round(DURATION * 1000), len(robot.joints))
    np.testing.assert_array_equal(run["t"], offline["t"])
    assert np.abs(run["q"] - offline["q"]).max() <= 1e-9
    assert np.abs(run["qd"] - offline["qd"]).max() <= 1e-6
    assert np.abs(run["q"][-1] - run["q"][0]).max() > 1e-5     # the arm moved


def test_a_bad_robot_parameter_stops_the_nodes_with_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(REPO))
    bad = tmp_path / "bad_robot.yaml"
    lwa4d = load_robot("lwa4d", check=False)
    bad.write_text(f"name: bad\nmodel: {{file: {lwa4d.model_file}}}\nbase_frame: arm_base_link\n"
                   f"tip_frame: arm_ee_link\njoints: {list(lwa4d.joints)}\n"
                   "q0_deg: [0, 0, 0, 0, 0, 170, 0]\n")   # joint 6 beyond its limit
    for node in ("sim_arm", "posture_controller"):
        procs = check_startup_errors(node, [
            ({"robot": "nope"}, "parameter robot: unknown robot 'nope'"),
            ({"robot": str(bad)}, "parameter robot: robot bad"),
        ], tmp_path / node)
        assert "q0 outside the joint limits" in procs[1].stderr, procs[1].output()

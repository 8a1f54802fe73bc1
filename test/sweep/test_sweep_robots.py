"""Sweeps per arm: the scenario file's ``robot`` (or ``--robot``) selects the arm, a scenario's
row is what the offline experiment of that arm gives, and the LWA4D's scenario ids do not
change."""

from dataclasses import replace

import pytest

from lwa4_posture_control.core.offline.experiment import (lap_duration, log_metrics, preset,
                                                          run_experiment)
from lwa4_posture_control.core.robot.description import load_robot, package_share
from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.sweep.scenario import experiment_config, run_scenario
from lwa4_posture_control.sweep.spec import load_spec, parse_spec, scenario_id

DOC = {"duration": 0.3, "path_duration": 10.0, "objectives": ["none", "minimize_force"],
       "governor": "iso_ts_15066", "objective_point": "contact",
       "human": {"body_region": "face", "x": 0.45, "y": [-0.4, -0.3], "z": 0.5}}


def test_the_default_robot_leaves_the_lwa4d_scenario_ids_unchanged():
    without = parse_spec(DOC).scenarios()
    named = parse_spec({**DOC, "robot": "lwa4d"}).scenarios()
    assert [scenario_id(s) for s in without] == [scenario_id(s) for s in named]
    assert all("robot" not in s for s in named)


def test_a_panda_scenario_is_the_panda_experiment(tmp_path):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    spec = parse_spec({**DOC, "robot": "panda"})
    scenarios = spec.scenarios()
    assert len(scenarios) == 4 and all(s["robot"] == "panda" for s in scenarios)
    lwa4d_ids = {scenario_id(s) for s in parse_spec(DOC).scenarios()}
    assert len({scenario_id(s) for s in scenarios} | lwa4d_ids) == 8
    settings = scenarios[1]            # none, the person at y = -0.3
    row = run_scenario(settings)
    assert row["robot"] == "panda" and row["status"] == "ok"
    # independently: the panda's default preset with the scenario's settings, as lwa4 experiment
    robot = load_robot("panda")
    config = preset("default", robot, duration=0.3, human=(0.45, -0.3, 0.5), body_region="face",
                    path_duration=10.0)
    config = replace(config, controller=config.controller.with_changes(
        objective="none", objective_point="contact", speed_governor="iso_ts_15066"))
    assert experiment_config(settings) == config
    metrics = log_metrics(run_experiment(config, robot.build_model()), robot.build_model(),
                          lap_duration(config))
    for column in ("max_tip_error_m", "min_distance_m", "min_permissible_speed", "max_speed_ratio"):
        assert row[column] == metrics[column], column
    # --robot replaces the file's robot
    path = tmp_path / "spec.yaml"
    path.write_text("duration: 0.3\nobjectives: [none]\nrobot: ur5\n"
                    "human: {body_region: face, x: 0.45, y: -0.3, z: 0.5}\n")
    assert load_spec(path).scenarios()[0]["robot"] == "ur5"
    assert load_spec(path, "panda").scenarios()[0]["robot"] == "panda"


def test_an_unknown_robot_is_refused_in_one_line():
    with pytest.raises(InvalidInput, match="unknown robot 'nope'; accepted: "):
        parse_spec({**DOC, "robot": "nope"})

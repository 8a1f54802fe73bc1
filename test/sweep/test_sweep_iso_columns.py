"""The sweep's ISO columns (sweep/scenario.py): the maxima within pfl_distance with their
clearance, F_clamp and the bound, each the value ``lwa4 experiment``'s metrics give for the
same settings; and the bound line the command prints (sweep/figures.py)."""

import math

import numpy as np
import pytest

from lwa4_posture_control.core.offline.experiment import lap_duration, log_metrics, run_experiment
from lwa4_posture_control.sweep import figures
from lwa4_posture_control.sweep.scenario import experiment_config, run_scenario
from lwa4_posture_control.sweep.spec import parse_spec
from lwa4_posture_control.sweep.store import rows_to_table

SPEC = {"params": "pfl_scenario.yaml", "duration": 1.0, "path_duration": 10.0,
        "governor": "iso_ts_15066", "objective_point": "contact", "objectives": ["none"],
        "human": {"body_region": "face", "x": [-0.45], "y": [-0.35], "z": [0.73]}}
COLUMNS = ("max_speed_ratio_near", "clearance_at_max_speed_ratio_near_m",
           "max_predicted_force_near_N", "clearance_at_max_predicted_force_near_m",
           "max_speed_ratio", "max_predicted_force_N", "max_clamping_force_N",
           "max_clamping_force_near_N", "clamping_force_limit_N", "bound_max_ratio_settled")


def test_a_row_holds_the_iso_maxima_within_pfl_distance_and_the_bound():
    from lwa4_posture_control import resources
    (settings,) = parse_spec(SPEC, "test", resources.config_path("pfl_scenario.yaml").parent).scenarios()
    row = run_scenario(settings)
    config = experiment_config(settings)
    from lwa4_posture_control.core.robot.model import ArmModel
    model = ArmModel()
    log = run_experiment(config, model)
    metrics = log_metrics(log, model, lap_duration(config))
    for column in COLUMNS:
        assert row[column] == metrics[column], column
    near = log["contact_distance"] <= config.controller.pfl_distance
    assert near.any()
    assert row["max_speed_ratio_near"] == pytest.approx(np.max(log["speed_ratio"][near]), rel=1e-12)
    assert row["clamping_force_limit_N"] == 65.0
    assert row["bound_held"] == 1.0

    table = rows_to_table([row, {**row, "scenario_id": "b", "bound_held": 0.0,
                                 "max_speed_ratio_near": 1.2,
                                 "clearance_at_max_speed_ratio_near_m": 0.05},
                           {**row, "scenario_id": "c", "status": "failed", "bound_held": math.nan}])
    line = figures.bound_line(table, "none")
    assert "held in 1 of 2 scenarios" in line and "1.200 at 0.050 m" in line
    assert "no scenario" in figures.bound_line(table, "minimize_force")

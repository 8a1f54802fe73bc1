"""The speed governor's analysis of a bag (analysis/governor.py, lwa4 analyze --params): σ, τ
and the lap time read back from the diagnostics equal the offline log's; the bound is checked
on the contact RECOMPUTED from the joint states and agrees with the in-loop figures; older bags
without σ get no governor analysis; the lap-time comparison against ``none``."""

import math
from dataclasses import replace

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.analysis.cli import analyze
from lwa4_posture_control.analysis.governor import lap_comparison
from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.offline.experiment import (ExperimentConfig, governor_metrics,
                                                          run_experiment)

LAP = 10.0
FACE = (-0.45, -0.35, 0.73)


@pytest.fixture(scope="module")
def scenario():
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    return ControllerConfig.from_parameters({**params, "objective": "none"})


@pytest.fixture(scope="module")
def governed_log(model, scenario):
    config = ExperimentConfig(controller=scenario, duration=LAP + 1.0, human=FACE, path_duration=LAP)
    return run_experiment(config, model)


def test_the_bag_gives_the_logs_lap_time_sigma_and_bound(governed_log, scenario, tmp_path):
    log = governed_log
    write_log_bag(log, tmp_path / "none")
    result = analyze([tmp_path / "none"], tmp_path / "out", figures=True, gif=False,
                     controller_config=scenario)
    m = result["metrics"]["none"]["governor"]
    expected = governor_metrics(log, LAP)                      # from the log's own arrays
    assert m["lap_time_s"] == expected["lap_time_s"] and LAP < m["lap_time_s"] < LAP + 1.0
    assert m["min_speed_scaling"] == expected["min_speed_scaling"] < 0.9
    bound = m["bound"]
    assert bound["held"] and bound["samples"] > 0
    # recomputed from the joint states, within pfl_distance: the in-loop values' check
    assert bound["settled_max_ratio"] == pytest.approx(expected["bound_max_ratio_settled"], rel=1e-6)
    assert (tmp_path / "out" / "speed_scaling.png").stat().st_size > 0


def test_a_bag_without_speed_scaling_gets_no_governor_analysis(governed_log, scenario, tmp_path):
    old = {k: v for k, v in governed_log.items() if k not in ("speed_scaling", "path_time")}
    write_log_bag(old, tmp_path / "old")
    result = analyze([tmp_path / "old"], tmp_path / "out", figures=False, gif=False,
                     controller_config=scenario)
    assert "governor" not in result["metrics"]["old"]
    assert "contact" in result["metrics"]["old"]


def test_lap_comparison_against_none():
    metrics = {"a/none": {"governor": {"lap_time_s": 12.0}},
               "a/minimize_force": {"governor": {"lap_time_s": 10.0}},
               "b": {"governor": {"lap_time_s": math.nan}}, "comparison": {}}
    c = lap_comparison(metrics)
    assert c["baseline"] == "a/none"
    assert c["runs"]["a/minimize_force"]["percent_sooner"] == pytest.approx(100 * 2 / 12)
    assert c["runs"]["a/minimize_force"]["lap_time_ratio"] == pytest.approx(1.2)
    assert math.isnan(c["runs"]["b"]["lap_time_ratio"])
    assert lap_comparison({"x": {"governor": {"lap_time_s": 1.0}}}) is None

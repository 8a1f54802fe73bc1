"""The suite's table (pfl_bench/suite.py) from known task results: T_best as the oracle's sum,
the captured share (T_none − T_obj)/(T_none − T_best), a lap not completed reported as a bound,
and the table re-rendered from results.json identical to the one written."""

import math
from dataclasses import replace

import pytest

from lwa4_posture_control.pfl_bench.scenario import load_suite
from lwa4_posture_control.pfl_bench.suite import rerender, summarise, write_results

OBJECTIVES = ("none", "minimize_force", "maximize_pfl_speed")


def _run(lap_time):
    return {"lap_s": 5.0, "lap_time_s": lap_time, "max_tip_error_after_2s_m": 1e-5,
            "max_subtask_error_after_2s": 0.01, "max_speed_fraction": 0.8, "min_distance_m": 0.05,
            "wall_s": 1.0, "bound_held": True, "min_speed_scaling": 0.7,
            "bound_max_ratio_settled": 1.0, "max_speed_ratio_near": 0.8}


@pytest.fixture
def report_inputs():
    scenario = replace(load_suite()[0], name="tiny", duration=8.0)
    results = {("tiny", "ungoverned"): {**_run(5.0), "binding_share": 0.4, "static_lap_time_s": 6.0,
                                        "task_over_speed_limit_samples": 0},
               ("tiny", "none"): _run(6.0), ("tiny", "minimize_force"): _run(math.nan),
               ("tiny", "maximize_pfl_speed"): _run(5.75),
               # σ_best 1 on half the path times, 0.8 on the other half: T_best = 2.5 + 2.5/0.8
               ("tiny", "oracle", 0): {"tau": [1.25, 3.75], "sigma_best": [1.0, 0.8],
                                       "sigma_reference": [1.0, 0.7], "postures": [10, 12]}}
    return [scenario], results


def test_captured_share_and_bounds(report_inputs):
    scenarios, results = report_inputs
    report = summarise(scenarios, results, OBJECTIVES)
    row = report["rows"][0]
    assert row["T_best_s"] == pytest.approx(2.5 + 2.5 / 0.8)
    assert row["criterion_met"]
    pfl = row["objectives"]["maximize_pfl_speed"]
    assert pfl["captured_share"] == pytest.approx((6.0 - 5.75) / (6.0 - row["T_best_s"]))
    assert pfl["percent_shorter"] == pytest.approx(100 * 0.25 / 6.0)
    unfinished = row["objectives"]["minimize_force"]
    assert not unfinished["completed"] and unfinished["T_s"] == 8.0     # at least the run
    assert report["summary"]["minimize_force"]["bounded"]
    assert not report["summary"]["maximize_pfl_speed"]["bounded"]


def test_table_rerendered_from_the_json(report_inputs, tmp_path):
    scenarios, results = report_inputs
    report = summarise(scenarios, results, OBJECTIVES)
    meta = {"command": "lwa4 pfl-bench", "commit": "x", "cpu": "cpu", "cores": 2, "workers": "1"}
    written = write_results(tmp_path, report, results, meta, OBJECTIVES)
    assert "> 8.0" in written and "not a certified safety function" in written
    assert rerender(tmp_path) == written

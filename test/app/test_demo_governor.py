"""lwa4 demo --governor-scenario without starting nodes: the controller gets the scenario file
as a second parameter file, the person is the scenario's face, and the summary reads the
analysis' governor figures (the DDS run itself: docs/speed-governor.md)."""

import json

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import CONTROLLER_NODE, load_ros_parameters
from lwa4_posture_control.app.demo import (GOVERNOR_FACE, GOVERNOR_PARAMS, contact_summary,
                                           governor_summary)
from lwa4_posture_control.app.processes import node_command


def test_the_scenario_file_is_a_second_params_file_and_matches_the_offline_command():
    scenario = resources.config_path(GOVERNOR_PARAMS)
    argv = node_command("posture_controller", {"objective": "none"}, (scenario,))
    files = [argv[i + 1] for i, a in enumerate(argv) if a == "--params-file"]
    assert files == [str(resources.config_path("posture_controller.yaml")), str(scenario)]
    params = load_ros_parameters(scenario, CONTROLLER_NODE)
    assert params["speed_governor"] == "iso_ts_15066" and params["human_body_region"] == "face"
    assert "--human " + " ".join(map(str, GOVERNOR_FACE)) in scenario.read_text()


def test_governor_summary_reads_the_analysis_metrics(tmp_path):
    metrics = {"none": {"governor": {"lap_time_s": 10.24, "min_speed_scaling": 0.749,
                                     "bound": {"safety_factor": 0.8, "held": True,
                                               "settled_worst_margin_m_s": -0.0008,
                                               "worst_margin_m_s": -0.02}}},
               "minimize_force": {"governor": {"lap_time_s": None, "min_speed_scaling": 0.5}},
               "lap_comparison": {"baseline": "none", "runs": {
                   "minimize_force": {"percent_sooner": 1.5}, "other": {"percent_sooner": -0.01}}}}
    (tmp_path / "metrics.json").write_text(json.dumps(metrics))
    lines = governor_summary(tmp_path / "metrics.json", ["none", "minimize_force", "other"])
    assert "lap 10.24 s" in lines[0] and "held" in lines[0] and "-0.0008" in lines[0]
    assert "lap -" in lines[1]
    assert "1.50 % sooner than none" in lines[2] and "0.01 % later than none" in lines[3]
    assert len(lines) == 4
    assert governor_summary(tmp_path / "missing.json", ["none"]) == []


def test_contact_summary_gives_the_maxima_within_pfl_distance_and_the_clamping_comparison(tmp_path):
    """The analysis' metrics.json as `lwa4 analyze` writes it (NaN as null)."""
    contact = {"min_distance_m": 0.046, "closest_region": "face", "closest_link": "arm_7_link",
               "min_permissible_speed_m_s": 0.147, "pfl_distance_m": 0.3,
               "max_speed_ratio_near": 0.921, "clearance_at_max_speed_ratio_near_m": 0.21,
               "max_predicted_force_near_N": 59.9, "clearance_at_max_predicted_force_near_m": 0.2,
               "max_clamping_force_near_N": 515.0, "clearance_at_max_clamping_force_near_m": 0.25,
               "max_speed_ratio": 1.07, "clearance_at_max_speed_ratio_m": 0.38,
               "max_predicted_force_N": 72.0, "clearance_at_max_predicted_force_m": 0.38,
               "max_clamping_force_N": 617.0, "clearance_at_max_clamping_force_m": 0.378,
               "force_limit_N": 65.0, "clamping_force_limit_N": 65.0}
    metrics = {"none": {"contact": contact},
               "minimize_force": {"contact": {**contact, "max_speed_ratio_near": None}},
               "clamping_comparison": {"run": "minimize_force", "against": {
                   "none": {"samples": 100, "fraction_of_time_lower": 0.7, "median_change_N": -9.8,
                            "median_change_percent": -2.7},
                   "maximize_force": {"samples": 0, "fraction_of_time_lower": None,
                                      "median_change_N": None, "median_change_percent": None}}}}
    (tmp_path / "metrics.json").write_text(json.dumps(metrics))
    lines = contact_summary(tmp_path / "metrics.json", ["none", "minimize_force"])
    assert "not a certified safety function" in lines[0]
    near, everything = lines[1].split("; all samples: ")
    assert "within pfl_distance 0.3 m: max v_c/v_max 0.921 at 0.210 m" in near
    assert "max F 59.9 N at 0.200 m" in near and "max F_clamp 515 N at 0.250 m" in near
    assert "F_T 65 N, F_s 65 N" in near
    assert "max v_c/v_max 1.070 at 0.380 m" in everything and "max F 72.0 N" in everything
    assert "max v_c/v_max" not in lines[3].split("; all samples: ")[0]   # null: left out
    assert "minimize_force vs none" in lines[4] and "lower 70 % of the time" in lines[4]
    assert "-9.8 N (-2.7 %)" in lines[4]
    assert "minimize_force vs maximize_force: no common samples" in lines[5]
    assert len(lines) == 6

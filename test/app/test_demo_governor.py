"""lwa4 demo --governor-scenario without starting nodes: the controller gets the scenario file
as a second parameter file, the person is the scenario's face, and the summary reads the
analysis' governor figures (the DDS run itself: docs/speed-governor.md)."""

import json

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import CONTROLLER_NODE, load_ros_parameters
from lwa4_posture_control.app.demo import GOVERNOR_FACE, GOVERNOR_PARAMS, governor_summary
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

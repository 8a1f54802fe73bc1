"""The suite per arm (``lwa4 pfl-bench --robot``; docs/posture-suite.md): each packaged arm has
its suite, placed around its rest tip; a scenario placed for another arm is refused with one
line; the issue-19 criterion holds on the Panda and the UR5 (ISO binds for >= 30 % of the
ungoverned lap of none, within the joint speed limits) and the shares by region add up to it;
the Panda's hands bind, checked independently by brute force (coal's distances by central
differences) at the IK postures along the path."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.app.cli import main
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.pfl_bench.oracle import Oracle
from lwa4_posture_control.pfl_bench.run import run_scenario
from lwa4_posture_control.pfl_bench.scenario import BENCH_PARAMS, BenchScenario, load_suite
from lwa4_posture_control.pfl_bench.suite import CRITERION

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pfl_brute_force import brute_scaling  # noqa: E402

ARMS = ("panda", "ur5")


def _scenario(arm, name):
    return next(s for s in load_suite(None, arm) if s.name == name)


@pytest.mark.parametrize("arm", ARMS)
def test_each_arm_has_its_suite_around_its_rest_tip(arm):
    scenarios = load_suite(None, arm)
    assert {s.name for s in scenarios} == {s.name for s in load_suite()}   # the LWA4D's four, placed anew
    for scenario in scenarios:
        assert scenario.robot == arm
        model = scenario.model()
        tip = model.tip_position(scenario.q0)
        config = scenario.controller_config("none")
        trajectory = config.make_trajectory(tip)
        np.testing.assert_allclose(trajectory.sample(trajectory.duration)[0], tip, atol=1e-4)  # rest to rest
        assert BenchScenario.from_dict(scenario.as_dict()) == scenario


def test_ur5_runs_with_its_own_gain():
    assert _scenario("ur5", "face_beside_wide_swing").controller_config("none").gains.k == 10.0   # config/robots/ur5.yaml


def test_the_lwa4d_suite_keeps_its_settings():
    for scenario in load_suite():
        assert scenario.robot == "lwa4d"
        expected = ControllerConfig.from_parameters({**scenario.params, **BENCH_PARAMS, "objective": "none"})
        assert scenario.controller_config("none") == expected


def test_a_scenario_placed_for_another_arm_is_refused():
    lwa4d_file = resources.config_path("pfl_bench") / "face_beside_wide_swing.yaml"
    panda_file = resources.config_path("pfl_bench/panda") / "handover_head_nearby.yaml"
    cases = [(lambda: load_suite([lwa4d_file], "panda"), "placed for robot lwa4d .*not panda"),
             (lambda: load_suite([panda_file, lwa4d_file]), "placed for robot lwa4d .*not panda"),
             (lambda: load_suite(None, str(resources.config_path("robots/panda.yaml"))),
              "no packaged pfl-bench suite"),
             (lambda: load_suite(None, "nosuch"), "unknown robot 'nosuch'")]
    for call, message in cases:
        with pytest.raises(InvalidInput, match=message) as info:
            call()
        assert "\n" not in str(info.value)


def test_cli_refuses_a_bad_robot_with_one_line(tmp_path, capsys):
    assert main(["pfl-bench", "--out", str(tmp_path / "out"), "--robot", "nosuch"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown robot 'nosuch'" in err[0]


@pytest.mark.parametrize("arm, name, region", [("ur5", "heads_over_workbench", "lower_arms_wrists")])
def test_iso_binds_per_arm_within_the_speed_limits(arm, name, region):
    """One closed-loop run per arm is seconds of CPU: the UR5's here, the Panda's by brute
    force below (both arms' every scenario: the criterion column of ``lwa4 pfl-bench``)."""
    scenario = _scenario(arm, name)
    lap = scenario.controller_config("none").make_trajectory(
        scenario.model().tip_position(scenario.q0)).duration
    result = run_scenario(replace(scenario, duration=lap + 0.05), "none", governed=False)
    assert result["binding_share"] >= CRITERION
    assert result["task_over_speed_limit_samples"] == 0
    assert result["max_speed_fraction"] < 1.0
    shares = result["binding_share_by_region"]
    assert sum(shares.values()) == pytest.approx(result["binding_share"])
    assert shares.get(region, 0.0) > 0.0, f"{region} must bind on the {arm}: {shares}"


def test_the_pandas_hands_bind_by_brute_force():
    oracle = Oracle(_scenario("panda", "handover_head_nearby"))
    taus = np.arange(0.025, oracle.lap, 0.05)
    found = []
    for tau, q in zip(taus, oracle.reference_postures(taus)):
        sigma, region = brute_scaling(oracle, q, tau)
        assert oracle.sigma(q, tau)[0] == pytest.approx(sigma, rel=1e-5)
        found.append((sigma, region))
    hands = [s for s, r in found if r == "hands_fingers" and s < 1.0]
    assert hands, "a hand must limit the path speed somewhere on the Panda's lap"
    assert np.mean([s < 1.0 for s, _ in found]) >= CRITERION

"""analysis.metrics: metrics recomputed from a bag equal the offline runner's for the same run."""


import numpy as np
import pytest

from lwa4_posture_control.analysis.bag import load_run
from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.analysis.metrics import compare_runs, configuration_changes, run_metrics
from lwa4_posture_control.core.offline.experiment import log_metrics


# Offline-log metrics from the diagnostics names a controller appends (older bags lack them).
SPEED_LIMIT_KEYS = {"speed_scaled_samples", "task_over_speed_limit_samples"}


def _assert_same(reference: dict, metrics: dict, skip=()):
    for key, value in reference.items():
        if key in skip:
            continue
        np.testing.assert_allclose(metrics[key], value, rtol=1e-12, atol=1e-15, equal_nan=True,
                                   err_msg=key)


@pytest.mark.parametrize("objective", ["minimize_force", "maximize_force"])
def test_bag_metrics_equal_offline_metrics(bags, offline_logs, model, objective):
    run = load_run(bags[objective], model.joint_names)
    metrics, rec = run_metrics(run, model)
    _assert_same(log_metrics(offline_logs[objective], model), metrics)
    assert metrics["warnings"] == []
    assert all(v["agree"] for v in metrics["agreement_with_diagnostics"].values())
    assert metrics["commands"]["invalid"] == 0
    assert metrics["commands"]["answering_recorded_state"] == len(offline_logs[objective]["t"])
    assert metrics["topics"]["/joint_states"]["duplicate_stamps"] == 0
    np.testing.assert_allclose(metrics["topics"]["/joint_states"]["stamp_rate_hz"], 1000.0)


def test_speed_limit_counts_from_appended_diagnostics(offline_logs, model, tmp_path):
    """A run whose speed limit scales the self-motion: the bag's counts equal the offline ones;
    a bag of an older controller (contract names only) omits them without failing."""
    log = dict(offline_logs["maximize_force"])
    scale = np.ones(len(log["t"]))
    scale[100:250] = 0.5
    over = np.zeros(len(log["t"]), dtype=bool)
    over[200:230] = True
    log["null_space_scale"], log["task_exceeds_speed_limit"] = scale, over
    write_log_bag(log, tmp_path / "new")
    write_log_bag(log, tmp_path / "old", speed_limit_diagnostics=False)
    new, _ = run_metrics(load_run(tmp_path / "new", model.joint_names), model)
    reference = log_metrics(log, model)
    assert reference["speed_scaled_samples"] == 150
    assert reference["task_over_speed_limit_samples"] == 30
    _assert_same(reference, new)
    old_run = load_run(tmp_path / "old", model.joint_names)
    assert old_run.diagnostic_names[-1] == "direction_from_human"
    old, _ = run_metrics(old_run, model)
    assert not SPEED_LIMIT_KEYS & set(old)
    _assert_same(reference, old, skip=SPEED_LIMIT_KEYS)
    assert old["warnings"] == []


def test_desired_trajectory_rebuilt_from_config_when_absent(offline_logs, model, tmp_path):
    log = offline_logs["minimize_force"]
    write_log_bag(log, tmp_path / "bag", skip_topics=("/posture_controller/tip_position_desired",
                                                     "/posture_controller/force_direction"))
    metrics, _ = run_metrics(load_run(tmp_path / "bag", model.joint_names), model)
    assert metrics["desired_source"].startswith("rebuilt")
    assert metrics["u_source"].startswith("default_direction")
    _assert_same(log_metrics(log, model), metrics)
    assert any("tip_position_desired not in the bag" in w for w in metrics["warnings"])


def test_bag_without_joint_states_gives_partial_analysis(offline_logs, model, tmp_path):
    write_log_bag(offline_logs["minimize_force"], tmp_path / "bag",
                  skip_topics=("/joint_states",))
    metrics, rec = run_metrics(load_run(tmp_path / "bag", model.joint_names), model)
    assert rec is None
    assert any("/joint_states absent" in w for w in metrics["warnings"])
    assert metrics["topics"]["/clock"]["count"] == 1000


def test_disagreement_with_diagnostics_is_reported(offline_logs, model, tmp_path):
    log = dict(offline_logs["minimize_force"])
    log["force_measure"] = log["force_measure"] * 1.01
    write_log_bag(log, tmp_path / "bag")
    metrics, _ = run_metrics(load_run(tmp_path / "bag", model.joint_names), model)
    assert not metrics["agreement_with_diagnostics"]["force_measure"]["agree"]
    assert any("force_measure disagrees" in w for w in metrics["warnings"])


def test_comparison_of_two_runs(bags, model):
    recs = {name: run_metrics(load_run(path, model.joint_names), model)[1]
            for name, path in bags.items()}
    result = compare_runs("minimize_force", recs["minimize_force"],
                          "maximize_force", recs["maximize_force"], after=0.5)
    assert result["common_span_s"] == [0.0, 0.999]
    assert 0.0 <= result["fraction_of_time_a_higher"] <= 1.0
    assert result["force_runs"]["compared_after_s"] == 0.5


def test_configuration_change_is_a_joint_speed_peak():
    t = np.arange(0, 20, 0.01)
    limit = np.full(7, 0.5)
    qd = np.zeros((t.size, 7))
    qd[:, 1] = 0.05 + 0.4 * np.exp(-((t - 14.2) / 0.3) ** 2)
    qd[:, 3] = -0.3 * np.exp(-((t - 14.3) / 0.3) ** 2)
    peaks = configuration_changes(t, qd, limit)
    assert len(peaks) == 1
    assert abs(peaks[0]["t_s"] - 14.2) < 0.02 and peaks[0]["fastest_joints"][:2] == [2, 4]
    assert configuration_changes(t, np.full((t.size, 7), 0.05), limit) == []


def _walking(t):
    return (-0.2 + 0.1 * t, 0.3, 0.6)


@pytest.mark.parametrize("clock, matched_by", [("sim", "header stamp"), ("wall", "bag time")])
def test_human_matched_on_its_clock(offline_logs, model, tmp_path, clock, matched_by):
    """A walking human stamped with simulated time (human_publisher with use_sim_time) is held
    by header stamp; one stamped with the wall clock by bag time; the same positions result."""
    log = offline_logs["minimize_force"]
    write_log_bag(log, tmp_path / "bag", human_position=_walking, human_clock=clock)
    run = load_run(tmp_path / "bag", model.joint_names)
    metrics, rec = run_metrics(run, model)
    assert metrics["human_matched_by"] == matched_by
    assert any("another clock" in n for n in metrics["notes"]) == (clock == "wall")
    # Expected: the position published at the last 1/30 s tick at or before each state.
    ticks, next_tick = [], 0.0
    for t in log["t"]:
        if t >= next_tick:
            ticks.append(t)
            next_tick += 1.0 / 30.0
    last = np.searchsorted(np.array(ticks), log["t"], side="right") - 1
    expected = np.array([_walking(ticks[i]) for i in last])
    np.testing.assert_allclose(rec.human, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("rate", [100.0, 0.0])
def test_thinned_auxiliary_topics_give_the_same_metrics_from_the_diagnostics(
        offline_logs, model, tmp_path, rate):
    """Today's layout (tip, desired tip, u in the diagnostics every cycle; their topics thinned
    to auxiliary_rate) gives the offline metrics, as the older layout (topics every cycle) does;
    the thinned topics carry the first step of each slot and agree with the diagnostics."""
    from lwa4_posture_control.interface import TIP_DIAGNOSTICS, TIP_POSITION_TOPIC
    log = offline_logs["minimize_force"]
    counts = write_log_bag(log, tmp_path / "new", auxiliary_rate=rate)
    write_log_bag(log, tmp_path / "old")
    steps = len(log["t"])
    stamps = np.round(np.asarray(log["t"]) * 1e9).astype(np.int64)
    slots = len(np.unique(stamps // round(1e9 / rate))) if rate else steps
    assert counts[TIP_POSITION_TOPIC] == slots < steps if rate else slots == steps
    assert counts["/posture_controller/diagnostics"] == steps
    new_run = load_run(tmp_path / "new", model.joint_names)
    assert new_run.diagnostic_names[-len(TIP_DIAGNOSTICS):] == list(TIP_DIAGNOSTICS)
    assert len(new_run.tip) == len(new_run.force_direction) == steps   # from the diagnostics
    np.testing.assert_array_equal(new_run.tip.values, np.asarray(log["x"]))
    np.testing.assert_array_equal(new_run.force_direction.values, np.asarray(log["u"]))
    thinned = sorted(new_run.contents.messages(TIP_POSITION_TOPIC),
                     key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    at = {int(s): k for k, s in enumerate(stamps)}
    for m in thinned:
        k = at[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec]
        assert (m.point.x, m.point.y, m.point.z) == tuple(log["x"][k])
    new, _ = run_metrics(new_run, model)
    old, _ = run_metrics(load_run(tmp_path / "old", model.joint_names), model)
    reference = log_metrics(log, model)
    _assert_same(reference, new)
    _assert_same(reference, old)
    assert new["u_source"].startswith("/posture_controller/diagnostics")
    assert old["u_source"] == "/posture_controller/force_direction"
    assert new["warnings"] == [] and old["warnings"] == []
    assert all(v["agree"] for v in new["agreement_with_diagnostics"].values())

"""analysis.contact: the contact safety recomputed from a bag's joint states and person input.

The reference is the offline runner's own contact log (the control session evaluated the
contact monitor inside the loop, once per step); the analysis rebuilds the person input from
the bag's person topics with the core's rules and evaluates the monitor again from q, q̇.
"""

from dataclasses import replace
import io

import numpy as np
import pytest

from lwa4_posture_control.analysis.bag import load_run
from lwa4_posture_control.analysis.cli import analyze
from lwa4_posture_control.analysis.contact import (ContactRecomputed, _time_over, agreement,
                                                   analyse_contact, contact_metrics,
                                                   contact_warnings)
from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.analysis.metrics import run_metrics
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.offline.experiment import preset, run_experiment
from lwa4_posture_control.core.safety.person_path import FixedPosition, WalkingPerson

PERSON = (-0.45, 0.35, 0.65)    # beside the rest tip (-0.496, 0, 0.727): the forearm is closest


@pytest.fixture(scope="module")
def contact_logs(model):
    """1 s offline runs with a person standing at PERSON (contact keys logged)."""
    logs = {}
    for objective in ("minimize_force", "maximize_force"):
        cfg = preset("default", duration=1.0)
        cfg = replace(cfg, human=PERSON,
                      controller=cfg.controller.with_changes(objective=objective))
        logs[objective] = run_experiment(cfg, model)
    return logs


def _recompute(path, model):
    run = load_run(path, model.joint_names)
    _, rec = run_metrics(run, model)
    return run, rec, analyse_contact(run, rec, model)


def test_recomputed_contact_equals_the_in_loop_contact_and_agrees_with_the_topic(
        contact_logs, model, tmp_path):
    log = contact_logs["minimize_force"]
    write_log_bag(log, tmp_path / "bag")
    run, rec, (metrics, crec) = _recompute(tmp_path / "bag", model)
    assert run.contact is not None and len(run.contact) == len(log["t"])
    # the recomputation, column by column, against the session's log of the same run
    np.testing.assert_allclose(crec.column("distance"), log["contact_distance"], rtol=1e-12)
    np.testing.assert_allclose(crec.column("reflected_mass"), log["reflected_mass"], rtol=1e-12)
    np.testing.assert_allclose(crec.column("approach_speed"), log["approach_speed"],
                               rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(crec.column("permissible_speed"), log["permissible_speed"],
                               rtol=1e-12)
    np.testing.assert_allclose(crec.column("clamping_force"), log["clamping_force"], rtol=1e-12)
    assert metrics["max_clamping_force_N"] == pytest.approx(np.nanmax(log["clamping_force"]),
                                                            rel=1e-12)
    assert metrics["samples_with_person"] == len(log["t"])
    assert metrics["min_distance_m"] == pytest.approx(np.nanmin(log["contact_distance"]), rel=1e-12)
    assert metrics["min_permissible_speed_m_s"] == pytest.approx(np.nanmin(log["permissible_speed"]),
                                                                 rel=1e-12)
    assert metrics["max_speed_ratio"] == pytest.approx(np.nanmax(log["speed_ratio"]), rel=1e-9)
    assert metrics["closest_region"] == str(log["body_region"])
    k = int(np.nanargmin(log["contact_distance"]))
    assert metrics["closest_link"] == str(log["contact_link_names"][log["contact_link"][k]])
    topic = metrics["agreement_with_contact_topic"]
    assert set(topic) == {"distance", "reflected_mass", "approach_speed", "permissible_speed",
                          "speed_ratio", "clamping_force"}
    assert all(v["agree"] and v["fraction_agreeing"] == 1.0 for v in topic.values()), topic


def test_a_topic_that_differs_is_reported_with_the_fraction_of_samples(contact_logs, model,
                                                                       tmp_path):
    log = dict(contact_logs["minimize_force"])
    log["reflected_mass"] = log["reflected_mass"].copy()
    log["reflected_mass"][120:130] *= 1.01   # 10 of 1000 samples, 20-29 ms after a person message
    log["permissible_speed"][110:120] *= 1.01   # 10-19 ms after one: the controller may lag there
    write_log_bag(log, tmp_path / "bag")
    _, _, (metrics, _) = _recompute(tmp_path / "bag", model)
    mass = metrics["agreement_with_contact_topic"]["reflected_mass"]
    assert not mass["agree"]
    assert mass["fraction_agreeing"] == pytest.approx(0.99)
    assert mass["max_rel_diff"] == pytest.approx(0.01 / 1.01, rel=1e-6)
    assert mass["settled_fraction_agreeing"] < 1.0
    speed = metrics["agreement_with_contact_topic"]["permissible_speed"]
    assert speed["fraction_agreeing"] == pytest.approx(0.99)
    assert speed["agree"] and speed["settled_fraction_agreeing"] == 1.0
    assert speed["settled_samples"] < speed["samples"]
    assert metrics["agreement_with_contact_topic"]["distance"]["agree"]
    warnings = contact_warnings(metrics)
    assert len(warnings) == 1 and "reflected_mass" in warnings[0]
    assert "permissible_speed" not in warnings[0]
    assert f"{100 * 10 / mass['settled_samples']:.2f} % of {mass['settled_samples']} samples" in warnings[0]


def test_approach_speed_is_the_rate_at_which_the_distance_closes(contact_logs, model, tmp_path):
    """Independent of the Jacobian: v_c = −ḋ for a person at rest (the closest point moves
    with its link; a central difference of the recomputed distance)."""
    log = contact_logs["maximize_force"]
    write_log_bag(log, tmp_path / "bag")
    _, rec, (_, crec) = _recompute(tmp_path / "bag", model)
    d, v_c, t = crec.column("distance"), crec.column("approach_speed"), crec.t
    link = crec.column("contact_link")
    same = (link[2:] == link[:-2]) & (d[2:] > 0) & (d[:-2] > 0)
    rate = (d[2:] - d[:-2]) / (t[2:] - t[:-2])
    inner = v_c[1:-1]
    assert same.sum() > 900
    scale = np.abs(inner[same]).max()
    assert scale > 1e-4                            # the arm does move
    np.testing.assert_allclose(-rate[same], inner[same], atol=2e-3 * scale)


def test_old_bags_still_analyse(offline_logs, model, tmp_path):
    """A bag without any person topic has no contact section; one with /human/position only
    (an older controller: no contact topic, no body points) gets the recomputation alone."""
    log = offline_logs["minimize_force"]
    write_log_bag(log, tmp_path / "plain")
    write_log_bag(log, tmp_path / "human", human_position=PERSON)
    result = analyze([tmp_path / "plain", tmp_path / "human"], tmp_path / "out", figures=True,
                     gif=False, stream=io.StringIO())
    plain, human = result["metrics"]["plain"], result["metrics"]["human"]
    assert "contact" not in plain
    assert "agreement_with_contact_topic" not in human["contact"]
    assert human["contact"]["samples_with_person"] == len(log["t"])
    assert human["contact"]["closest_region"] == "chest"       # human_body_region default
    assert not any("contact" in w for w in plain["warnings"] + human["warnings"])
    assert (tmp_path / "out" / "contact_distance_mass.png").is_file()
    assert result["warnings"] == []


def test_body_points_are_used_and_go_stale_after_human_timeout(offline_logs, model, tmp_path):
    """Body points sent for the first 0.2 s only: the person is known until the last of
    them is human_timeout old, never after; the hand region is found closest when the hand is."""
    log = offline_logs["minimize_force"]
    person = WalkingPerson(FixedPosition(PERSON))
    last = [None]

    def points(t):
        last[0] = t
        return person.at(t) if t < 0.2 else np.full((4, 3), np.nan)   # then: rejected
    write_log_bag(log, tmp_path / "bag", human_body_points=points)
    run = load_run(tmp_path / "bag", model.joint_names)
    _, rec = run_metrics(run, model)
    config = ControllerConfig.from_parameters({})
    crec = ContactRecomputed(run, rec, model, config)
    sent = run.body_points.stamp_ns / 1e9
    last_valid = sent[sent < 0.2].max()
    known = ~np.isnan(crec.column("distance"))
    expected = rec.t - last_valid <= config.human_timeout
    np.testing.assert_array_equal(known, expected & (rec.t >= sent[0]))
    assert crec.rejected == np.count_nonzero(sent >= 0.2)
    m = contact_metrics(crec)
    regions = set(r for r in crec.region if r)
    assert regions <= set(config.body_point_regions)
    # the reported region is the region of the sphere whose surface is closest
    k = int(np.nanargmin(crec.column("distance")))
    d = [np.linalg.norm(p - crec.values[k, 3:6]) - r for p, r in
         zip(person.at(0.0), config.body_point_radii)]
    assert m["closest_region"] == config.body_point_regions[int(np.argmin(d))]


def test_agreement_and_time_over_limit_helpers():
    a = np.array([1.0, 2.0, np.inf, np.nan, 5.0])
    b = np.array([1.0, 2.0 + 1e-3, np.inf, 4.0, 5.0])
    result = agreement(a, b)
    assert result["samples"] == 4 and result["fraction_agreeing"] == 0.75
    assert result["max_abs_diff"] == pytest.approx(1e-3)
    t = np.arange(10) * 0.1
    flag = np.zeros(10, dtype=bool)
    flag[[2, 3, 9]] = True
    assert _time_over(t, flag) == pytest.approx(0.3)


def test_a_person_on_the_wall_clock_is_matched_by_bag_time(contact_logs, model, tmp_path):
    """human_publisher without use_sim_time stamps with the wall clock: matched by bag time,
    the recomputation still equals the in-loop contact (a standing person)."""
    log = contact_logs["maximize_force"]
    write_log_bag(log, tmp_path / "bag", human_clock="wall")
    _, _, (metrics, crec) = _recompute(tmp_path / "bag", model)
    assert metrics["person_matched_by"] == "bag time"
    assert metrics["samples_with_person"] == len(log["t"])
    np.testing.assert_allclose(crec.column("distance"), log["contact_distance"], rtol=1e-12)
    assert all(v["agree"] for v in metrics["agreement_with_contact_topic"].values())


def test_analyze_compares_the_clamping_force_of_minimize_force_with_maximize_force(
        contact_logs, model, tmp_path):
    """From the bags' joint states: F_clamp recomputed per run, and how often minimize_force's
    is lower at the same path time (here τ = t: no governor), as from the logs directly."""
    bags = []
    for objective, log in contact_logs.items():
        bags.append(tmp_path / objective / "bag")
        write_log_bag(log, bags[-1], human_position=PERSON, auxiliary_rate=100.0)
    stream = io.StringIO()
    result = analyze(bags, tmp_path / "out", figures=False, stream=stream)
    comparison = result["metrics"]["clamping_comparison"]
    assert comparison["run"] == "minimize_force" and list(comparison["against"]) == ["maximize_force"]
    c = comparison["against"]["maximize_force"]
    a, b = contact_logs["minimize_force"]["clamping_force"], contact_logs["maximize_force"]["clamping_force"]
    assert c["samples"] == a.size
    assert c["fraction_of_time_lower"] == pytest.approx(np.mean(a < b), abs=1e-12)
    assert c["median_change_N"] == pytest.approx(np.median(a - b), rel=1e-9)
    assert "clamping force F_clamp minimize_force vs maximize_force (same path time)" in stream.getvalue()
    contact = result["metrics"]["minimize_force"]["contact"]
    assert contact["clamping_force_limit_N"] == 140.0                # F_s of the chest
    assert contact["agreement_with_contact_topic"]["clamping_force"]["agree"]


def test_a_governed_run_recomputes_the_motion_terms_of_the_commanded_path(model, tmp_path):
    """With the governor slowing the path, the monitor's ẍ_d (the second difference of the
    last three commanded x_d, core.safety.contact_motion.commanded_acceleration) is rebuilt
    from the recorded x_d: v_max and v_c/v_max agree with the in-loop log to rounding."""
    from lwa4_posture_control import resources
    from lwa4_posture_control.core.control.config import CONTROLLER_NODE, load_ros_parameters
    from lwa4_posture_control.core.offline.experiment import session_config
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    cfg = preset("default", duration=1.0, human=(-0.45, -0.35, 0.73), body_region="face",
                 path_duration=2.0)
    cfg = replace(cfg, controller=ControllerConfig.from_parameters(
        {**params, "objective": "none", "speed_governor": "iso_ts_15066"}))
    log = run_experiment(cfg, model)
    assert (log["speed_scaling"] < 1.0).sum() > 100 and np.nanmin(log["contact_distance"]) < 0.3
    write_log_bag(log, tmp_path / "bag")
    run = load_run(tmp_path / "bag", model.joint_names)
    _, rec = run_metrics(run, model)
    metrics, crec = analyse_contact(run, rec, model, session_config(cfg))
    for name in ("permissible_speed", "speed_ratio"):
        np.testing.assert_allclose(crec.column(name), log[name], rtol=1e-12, err_msg=name)
        assert metrics["agreement_with_contact_topic"][name]["fraction_agreeing"] == 1.0

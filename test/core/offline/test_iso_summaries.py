"""The ISO summaries of a run: maxima within pfl_distance with their clearance (beside the
all-samples ones), F_clamp in log.npz and metrics.json, and what minimize_force buys in
clamping force against none and maximize_force (core/offline/metrics.py, experiment.py).
Each against a computation of its own: brute-force loops, a synthetic pair of runs with a
known answer, and scipy's LP at the logged contact points."""

import json
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from lwa4_posture_control.core.offline.experiment import preset, run_objectives
from lwa4_posture_control.core.offline.metrics import compare_clamping, contact_maxima
from lwa4_posture_control.metrics_table import describe_clamping_comparison, format_contact_maxima

FACE = (-0.45, -0.35, 0.73)


def test_contact_maxima_are_taken_within_pfl_distance_with_their_clearance():
    rng = np.random.default_rng(5)
    distance = rng.uniform(0.0, 0.8, 500)
    distance[rng.random(500) < 0.1] = np.nan                 # no person known
    ratio, force = rng.uniform(0.0, 1.5, 500), rng.uniform(0.0, 90.0, 500)
    force[7] = np.nan
    distance[11], ratio[11] = 0.6, 2.0                       # the all-samples maximum, far away
    got = contact_maxima(distance, 0.3, {"speed_ratio": (ratio, ""), "predicted_force": (force, "_N")})
    for name, values, unit in (("speed_ratio", ratio, ""), ("predicted_force", force, "_N")):
        for suffix, limit in (("_near", 0.3), ("", math.inf)):
            best, clearance = -math.inf, None
            for d, v in zip(distance, values):                # brute force
                if not math.isnan(d) and not math.isnan(v) and d <= limit and v > best:
                    best, clearance = v, d
            assert got[f"max_{name}{suffix}{unit}"] == best
            assert got[f"clearance_at_max_{name}{suffix}_m"] == clearance
    assert got["contact_samples_near"] == int(np.sum(np.nan_to_num(distance, nan=9.0) <= 0.3))
    assert got["max_speed_ratio"] == 2.0 and got["clearance_at_max_speed_ratio_m"] == 0.6
    assert got["max_speed_ratio_near"] < 1.5
    far = contact_maxima(distance + 1.0, 0.3, {"speed_ratio": (ratio, "")})
    assert far["contact_samples_near"] == 0 and math.isnan(far["max_speed_ratio_near"])
    assert "within pfl_distance 0.3 m: no sample" in format_contact_maxima(far)


def test_clamping_comparison_pairs_samples_at_the_same_path_time():
    """Run a at full speed (τ = t), run b governed (τ = t/2, with a stop): a is 5 N lower on
    the first 60 % of the path and 5 N higher after; pairing by t instead of τ would not see it."""
    t_a = np.arange(0.0, 10.0, 1e-3)
    tau_a = t_a
    f_a = 100.0 + tau_a + np.where(tau_a < 6.0, -5.0, 5.0)
    t_b = np.arange(0.0, 22.0, 1e-3)
    tau_b = np.clip(np.where(t_b < 4.0, t_b / 2, np.where(t_b < 6.0, 2.0, (t_b - 2.0) / 2)), 0, 10)
    f_b = 100.0 + tau_b
    f_b[:50] = np.nan                                      # no person yet in b
    result = compare_clamping(tau_a, f_a, tau_b, f_b)
    inside = tau_a >= tau_b[50]
    assert result["samples"] == int(inside.sum())
    assert result["fraction_of_time_lower"] == pytest.approx(np.mean(tau_a[inside] < 6.0), abs=1e-3)
    assert result["median_change_N"] == pytest.approx(-5.0, abs=1e-2)
    assert result["median_change_percent"] < 0.0
    none = compare_clamping(tau_a, f_a, tau_b, np.full_like(f_b, np.nan))
    assert none["samples"] == 0 and math.isnan(none["median_change_N"])


@pytest.fixture(scope="module")
def three_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("iso")
    config = preset("default", duration=1.5, human=FACE, body_region="face")
    metrics = run_objectives(config, ["none", "minimize_force", "maximize_force"], out)
    return out, metrics


def _lp_clamping(model, q, link_name, point, direction):
    """max F s.t. |g + J_cᵀu F| ≤ τ_max by scipy, with J_c of the logged point (base frame)."""
    m = model.model
    d = m.createData()
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    joint = m.frames[m.getFrameId(link_name)].parentJoint
    world = model._R_base @ point + model._p_base
    J6 = pin.getJointJacobian(m, d, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    J = model._R_base.T @ (J6[:3] + np.cross(J6[3:].T, world - d.oMi[joint].translation).T)
    w = J.T @ direction
    g = pin.computeGeneralizedGravity(m, d, q)
    tau = model.limits.effort
    res = linprog([-1.0], A_ub=np.concatenate([w, -w])[:, None],
                  b_ub=np.concatenate([tau - g, tau + g]), bounds=[(0, None)], method="highs")
    assert res.status == 0
    return -res.fun


def test_log_holds_f_clamp_and_f_s_and_they_match_the_lp(three_runs, model):
    out, metrics = three_runs
    log = dict(np.load(out / "none" / "log.npz"))
    assert float(log["pfl_distance"]) == pytest.approx(0.3)
    assert np.all(log["clamping_force_limit"] == 65.0)           # F_s of the face
    for k in (0, 400, 900, 1499):
        u = log["body_point"][k] - log["contact_point"][k]
        link = str(log["contact_link_names"][log["contact_link"][k]])
        # u_c points to the face sphere's centre, the body point lies on that line
        centre_direction = (np.array(FACE) - log["contact_point"][k])
        centre_direction /= np.linalg.norm(centre_direction)
        assert np.allclose(u / np.linalg.norm(u), centre_direction, atol=1e-6)
        expected = _lp_clamping(model, log["q"][k], link, log["contact_point"][k], centre_direction)
        assert log["clamping_force"][k] == pytest.approx(expected, rel=1e-6)
    m = metrics["none"]
    assert m["max_clamping_force_N"] == pytest.approx(np.nanmax(log["clamping_force"]))
    near = log["contact_distance"] <= 0.3
    assert m["contact_samples_near"] == int(near.sum())
    if near.any():
        assert m["max_speed_ratio_near"] == pytest.approx(np.max(log["speed_ratio"][near]))
        assert m["max_predicted_force_near_N"] == pytest.approx(np.max(log["predicted_force"][near]))
    assert m["clamping_force_limit_N"] == 65.0


def test_metrics_json_compares_minimize_force_with_none_and_maximize_force(three_runs):
    out, metrics = three_runs
    written = json.loads((out / "metrics.json").read_text())
    comparison = written["clamping_comparison"]
    assert comparison["run"] == "minimize_force"
    assert set(comparison["against"]) == {"none", "maximize_force"}
    logs = {name: dict(np.load(out / name / "log.npz")) for name in ("none", "minimize_force",
                                                                      "maximize_force")}
    for other, c in comparison["against"].items():
        # governor off: path time = t, so the pairing is sample by sample
        a, b = logs["minimize_force"]["clamping_force"], logs[other]["clamping_force"]
        assert c["samples"] == a.size
        assert c["fraction_of_time_lower"] == pytest.approx(np.mean(a < b))
        assert c["median_change_N"] == pytest.approx(np.median(a - b))
    lines = describe_clamping_comparison(comparison)
    assert len(lines) == 2 and all("% of the time, median change" in line for line in lines)


def test_a_clamping_force_the_drives_do_not_bound_prints_as_unbounded():
    """Far from the person the lever J_cᵀu_c nearly vanishes and F_clamp reaches 10⁶ N: the
    summary says unbounded above clamping.UNBOUNDED_FACTOR·F_s and keeps the figure within
    pfl_distance as it is; F_clamp = ∞ (no joint carries the force) is unbounded too."""
    from lwa4_posture_control.core.safety.clamping import UNBOUNDED_FACTOR
    m = {"pfl_distance_m": 0.3, "clamping_force_limit_N": 65.0, "force_limit_N": 65.0,
         "max_clamping_force_near_N": 515.0, "clearance_at_max_clamping_force_near_m": 0.25,
         "max_clamping_force_N": 1.9e6, "clearance_at_max_clamping_force_m": 0.9}
    near, everything = format_contact_maxima(m).split("; all samples: ")
    assert "max F_clamp 515 N at 0.250 m" in near and "F_s 65 N" in near
    assert everything == f"max F_clamp unbounded (> {UNBOUNDED_FACTOR * 65:.0f} N) at 0.900 m"
    at_bound = format_contact_maxima({**m, "max_clamping_force_N": UNBOUNDED_FACTOR * 65.0})
    assert at_bound.endswith("max F_clamp 650 N at 0.900 m")
    infinite = format_contact_maxima({**m, "max_clamping_force_N": math.inf})
    assert "unbounded (> 650 N)" in infinite
    no_limit = format_contact_maxima({k: v for k, v in m.items() if k != "clamping_force_limit_N"})
    assert "1900000 N" in no_limit          # without F_s there is no bound to state

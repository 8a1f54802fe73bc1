"""Closed-loop targets of the paper experiment on the full 20 s runs.

Each preset runs once per module (minimise and maximise the static force along x).
"""

import numpy as np
import pytest

from lwa4_posture_control.core.offline.experiment import (PAPER_OBJECTIVES, preset,
                                                          run_experiment, log_metrics)
from lwa4_posture_control.core.offline.metrics import compare_force_runs
from dataclasses import replace


def _runs(model, name):
    cfg = preset(name)
    logs = {}
    for objective in PAPER_OBJECTIVES:
        c = replace(cfg, controller=cfg.controller.with_changes(objective=objective))
        logs[objective] = run_experiment(c, model)
    return logs


@pytest.fixture(scope="module")
def full_runs(model):
    return _runs(model, "default")


@pytest.fixture(scope="module")
def paper_runs(model):
    return _runs(model, "paper")


def test_log_layout(full_runs):
    log = full_runs["minimize_force"]
    steps = 20000
    for key, shape in (("t", (steps,)), ("q", (steps, 7)), ("qd", (steps, 7)), ("tau", (steps, 7)),
                       ("x", (steps, 3)), ("x_desired", (steps, 3)), ("u", (steps, 3)),
                       ("objective", (steps,)), ("e_N", (steps,))):
        assert log[key].shape == shape, key
    assert float(log["dt"]) == 1e-3 and list(log["joint_names"]) == [f"arm_{i}_joint" for i in range(1, 8)]
    assert np.all(np.isfinite(log["tau"]))


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_full_mode_1khz_tracks_within_0_01_mm(full_runs, model, objective):
    m = log_metrics(full_runs[objective], model)
    print(objective, "max tip error after 2 s [mm]:", m["max_tip_error_after_2s_m"] * 1e3)
    assert m["max_tip_error_after_2s_m"] <= 1e-5


@pytest.mark.parametrize("objective", PAPER_OBJECTIVES)
def test_paper_preset_tracks_within_0_7_mm(paper_runs, model, objective):
    m = log_metrics(paper_runs[objective], model)
    print(objective, "paper preset max tip error [mm]:", m["max_tip_error_m"] * 1e3)
    assert m["max_tip_error_m"] <= 0.7e-3


@pytest.mark.parametrize("runs", ["full_runs", "paper_runs"])
def test_subtask_error_bounded_after_transient(request, model, runs):
    for objective, log in request.getfixturevalue(runs).items():
        m = log_metrics(log, model)
        assert m["max_subtask_error_after_2s"] <= 0.015, objective


@pytest.mark.parametrize("runs", ["full_runs", "paper_runs"])
def test_minimisation_keeps_force_measure_higher_than_maximisation(request, runs):
    logs = request.getfixturevalue(runs)
    a, b = logs["minimize_force"], logs["maximize_force"]
    cmp = compare_force_runs(a["t"], a["force_measure"], b["t"], b["force_measure"], after=5.0)
    print(runs, "end ratio uᵀJJᵀu min/max:", cmp["end_ratio"])
    after = a["t"] >= 5.0
    assert np.all(a["force_measure"][after] > b["force_measure"][after])
    assert cmp["minimize_higher_at_every_sample"] and cmp["end_ratio"] > 1.0
    # the maximisation run really lowered uᵀJJᵀu (the posture changed)
    assert b["force_measure"][-1] < 0.9 * b["force_measure"][0]


@pytest.mark.parametrize("runs", ["full_runs", "paper_runs"])
def test_joint_speeds_and_positions_within_urdf_limits(request, model, runs):
    for objective, log in request.getfixturevalue(runs).items():
        assert np.all(np.abs(log["qd"]) <= model.limits.velocity), objective
        assert np.all(log["q"] >= model.limits.lower) and np.all(log["q"] <= model.limits.upper)
        assert log["limit_violations"].tolist()[:2] == [0, 0]   # the simulator saw none either

"""One closed-loop run of a benchmark scenario (pfl_bench/run.py): the governor holds its
bound when the binding body point is not the closest one (two faces, the arm receding from one
while it approaches the other), and maximize_pfl_speed runs stable (joint speeds within
speed_limit_fraction, ‖ė_N‖ bounded) through the switch of the binding pair."""

from dataclasses import replace

import pytest

from lwa4_posture_control.core.safety.governor import BOUND_TOLERANCE
from lwa4_posture_control.pfl_bench.run import run_scenario
from lwa4_posture_control.pfl_bench.scenario import load_suite


@pytest.fixture(scope="module")
def swing():
    """The two-face swing up to just after the second face starts to bind (τ ≈ 2.7 s)."""
    scenario = next(s for s in load_suite() if s.name == "face_beside_wide_swing")
    return replace(scenario, duration=3.4)


@pytest.mark.parametrize("objective", ["none", "maximize_pfl_speed"])
def test_bound_held_when_the_binding_face_is_not_the_closest(model, swing, objective):
    result = run_scenario(swing, objective, model=model)
    assert result["min_speed_scaling"] < 0.8, "the scenario must make the governor act"
    assert result["bound_max_ratio_settled"] <= 1.0 + BOUND_TOLERANCE
    assert result["max_speed_ratio_near"] <= 1.0
    assert result["bound_held"]
    fraction = swing.controller_config(objective).limits.speed_limit_fraction
    assert result["max_speed_fraction"] <= fraction * (1 + BOUND_TOLERANCE)
    assert result["max_subtask_error_after_2s"] < 0.05          # rad/s: no runaway


def test_speed_ratio_where_no_speed_is_safe_counts_an_approach_against_the_bound():
    """core/offline/metrics.speed_ratio (the suite's and the experiment's bound): v_max = 0 (the drift alone passes F_T): an approach is +∞, a retreat −∞, never NaN,
    as the monitor's own speed_ratio (core/safety/contact.py)."""
    import numpy as np
    from lwa4_posture_control.core.offline.metrics import speed_ratio
    v_c = np.array([0.2, -0.1, 0.0, 0.3])
    v_max = np.array([0.0, 0.0, 0.0, 0.6])
    ratio = speed_ratio(v_c, v_max)
    assert not np.isnan(ratio).any()
    assert ratio[0] == np.inf and ratio[1] == -np.inf
    assert ratio[3] == v_c[3] / v_max[3]

"""The speed governor in the closed loop, offline (controller ↔ simulator, core/control/session.py):
the ISO/TS 15066 bound on the simulated approach speed, the lap after the person leaves, bounded
torque increments, a stale person, and the governor's inertness without a person.

Scenario: config/pfl_scenario.yaml (a wide 10 s lap of the closed curve) with a face. The
bound is checked on the simulated approach speed v_c = u_cᵀJ_cq̇ (the contact monitor's), not
on the governor's own prediction; governor.BOUND_TOLERANCE (1 % of the budget) covers the
controller's tracking of the commanded velocity (µm tip errors, the self-motion's ė_N).
"""

from dataclasses import replace

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.offline.experiment import (ExperimentConfig, governor_metrics,
                                                          run_experiment)
from lwa4_posture_control.core.safety.governor import BOUND_TOLERANCE, RATE_LIMIT, stop_time
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.robot.simulator import ArmSimulator

LAP = 10.0
FACE_BESIDE_PATH = (-0.45, -0.35, 0.73)   # docs/speed-governor.md's scenario
FACE_ON_PATH = (-0.46, -0.22, 0.73)       # where the tip passes at θ = 3π/2
FAR_AWAY = (3.0, 0.0, 0.9)


def _scenario(governor="iso_ts_15066", **changes) -> ControllerConfig:
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    return ControllerConfig.from_parameters({**params, "objective": "none",
                                             "human_body_region": "face",
                                             "speed_governor": governor, **changes})


def _run(config, duration, human_at):
    """1 kHz loop; ``human_at(t)`` gives the person's position or None (not offered). Returns
    t, σ, τ, the person status and the tip error ‖x_d − x‖ [m] per cycle."""
    from lwa4_posture_control.core.offline.experiment import PAPER_Q0
    from lwa4_posture_control.core.robot.model import ArmModel
    model = _run.model = getattr(_run, "model", None) or ArmModel()
    session, sim = ControlSession(model, config), ArmSimulator(model, np.array(PAPER_Q0))
    rows = []
    for k in range(int(round(duration * 1000))):
        t = k / 1000.0
        human = human_at(t)
        step = session.step(sim.q, sim.qd, t, human=None if human is None else np.array(human))
        out = step.output
        rows.append((t, step.speed_scaling, step.path_time, step.person,
                     float(np.linalg.norm(out.x_desired - out.x))))
        sim.step(out.tau, 1e-3)
    t, sigma, tau, person, error = zip(*rows)
    return np.array(t), np.array(sigma), np.array(tau), person, np.array(error)


def _assert_tracks_while_sigma_changes(t, sigma, error, max_rate):
    """The issue's target, tip error ≤ 0.01 mm after 2 s, in a run where σ changes at least at
    ``max_rate`` [1/s] (and within the follower's RATE_LIMIT): x_d, ẋ_d, ẍ_d are one curve
    (test_governor.py), so eq. (2)'s feed-forward holds whatever σ does."""
    rate = np.abs(np.diff(sigma)) / np.diff(t)
    after = t >= 2.0
    print(f"max |σ̇| {rate.max():.2f} /s, max tip error after 2 s {1e3 * error[after].max():.4f} mm")
    assert max_rate * (1.0 - 1e-9) <= rate.max() <= RATE_LIMIT * (1.0 + 1e-9)
    assert error[after].max() <= 1e-5


@pytest.fixture(scope="module")
def runs_on_the_path(model):
    """The face on the path, governor off and on (one lap)."""
    logs = {}
    for governor in ("off", "iso_ts_15066"):
        config = ExperimentConfig(controller=_scenario(governor), duration=LAP, human=FACE_ON_PATH,
                                  body_region="face", path_duration=LAP)
        logs[governor] = run_experiment(config, model)
    return logs


def test_with_a_person_on_the_path_the_bound_holds_once_the_governor_is_active(runs_on_the_path):
    off, on = runs_on_the_path["off"], runs_on_the_path["iso_ts_15066"]
    assert np.nanmax(off["speed_ratio"]) > 1.0            # without it, ISO's limit is exceeded
    metrics = governor_metrics(on, LAP)
    print("governor on the path:", metrics, "off: max ratio", np.nanmax(off["speed_ratio"]))
    assert metrics["time_within_pfl_distance_s"] > 1.0 and metrics["min_speed_scaling"] < 0.9
    assert metrics["bound_max_ratio_settled"] <= 1.0 + BOUND_TOLERANCE
    # the samples before the governor settled are the entries into pfl_distance: all of them
    # within stop_time() of an entry, none closer to the face than 0.1 m
    over = np.flatnonzero(on["approach_speed"] > on["speed_budget"] * (1 + BOUND_TOLERANCE))
    assert np.all(on["contact_distance"][over] > 0.1)
    assert on["safety_factor"] == pytest.approx(0.8)
    assert np.all(on["speed_scaling"] >= 0.0) and np.all(on["speed_scaling"] <= 1.0)


def test_torque_increments_stay_bounded(runs_on_the_path):
    """The governor adds no torque steps: the largest change of τ between cycles is within
    the ungoverned run's plus what σ̈ ≤ J allows (M·J⁺·J·dt·|x′| ≲ 0.1 N·m here)."""
    increments = {name: np.abs(np.diff(log["tau"], axis=0)).max() for name, log in runs_on_the_path.items()}
    print("max |Δτ| per cycle [N·m]:", increments)
    assert increments["iso_ts_15066"] <= 1.5 * increments["off"] + 0.1


def test_the_lap_completes_after_the_person_leaves_and_sigma_returns_to_one():
    leaves = 6.0                                            # after the closest pass (~4.6 s)
    t, sigma, tau, _, error = _run(_scenario(), 14.0, lambda t: FACE_ON_PATH if t < leaves else FAR_AWAY)
    assert sigma[t < leaves].min() < 0.9                    # it did slow down for the person
    back = t >= leaves + stop_time(1.0) + 0.05
    assert np.all(sigma[back] == 1.0)
    lap = t[np.argmax(tau >= LAP)]
    assert tau[-1] >= LAP and LAP < lap < t[-1]            # completed, later than unhindered
    assert np.all(np.diff(tau) >= 0.0)
    _assert_tracks_while_sigma_changes(t, sigma, error, 2.0)   # slowing, then back to 1


def test_a_stale_person_makes_sigma_fall_to_stale_scaling():
    config = _scenario()
    gone = 2.0
    t, sigma, _, person, error = _run(config, 3.5, lambda t: FAR_AWAY if t < gone else None)
    assert np.all(sigma[t < gone] == 1.0)                  # far: full speed
    stale_from = gone + config.human_timeout
    assert person[int(stale_from * 1000) + 5] == "stale"
    deadline = stale_from + stop_time(1.0 - config.stale_scaling) + 0.002
    assert np.all(sigma[t >= deadline] <= config.stale_scaling + 1e-12)
    assert np.all(np.diff(sigma[t >= gone]) <= 1e-15)     # missing data never makes it faster
    _assert_tracks_while_sigma_changes(t, sigma, error, RATE_LIMIT)   # 1 → 0.25 at A


def test_without_a_person_the_governed_run_equals_the_ungoverned_one_bit_for_bit(model):
    base = ExperimentConfig(controller=_scenario("off"), duration=3.0, path_duration=LAP)
    off = run_experiment(base, model)
    on = run_experiment(replace(base, controller=_scenario("iso_ts_15066")), model)
    assert np.array_equal(off["tau"], on["tau"]) and np.array_equal(off["q"], on["q"])
    assert np.all(on["speed_scaling"] == 1.0) and np.array_equal(on["path_time"], off["t"])
    assert np.all(off["speed_scaling"] == 1.0)

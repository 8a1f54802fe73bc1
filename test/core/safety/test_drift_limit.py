"""The permissible approach speed with the drift (core/safety/drift_limit.py) against
independent computations: v* (the lowest speed whose peak passes F_T) against a scan and
bisection of the forced closed form (``drift_controlled_peak_force``: eigen-decomposition, no
propagator), for b < 0, b = 0, b > 0 and the drift alone past F_T; the peak on the stored
unit responses against the propagated one; and v_max = 0 through the contact kernel, the
monitor and the governor in a short closed loop (σ → 0, nothing NaN)."""

import math
import numpy as np
import pytest
import yaml

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.control.trajectory import ClosedCurve
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.core.safety.body_model import BODY_MODEL_FILE, load_body_model
from lwa4_posture_control.core.safety.contact_motion import drift_controlled_peak_force
from lwa4_posture_control.core.safety.controlled_contact import (HORIZON_PERIODS, SAMPLES_PER_PERIOD,
                                                                 peak_kernel, propagator)
from lwa4_posture_control.core.safety.drift_limit import (permissible_speed, response_peak,
                                                          responses)

GAINS = (400.0, 40.0, 50.0)


@pytest.fixture(scope="module")
def body():
    return load_body_model()


def force_limit(region) -> float:
    return region.transient_factor * region.max_force


def brute_force_speed(a_r, a_n, region, drift, top, grid=160):
    """inf{v ≥ 0: F(v) > F_T} from the forced closed form: the first grid speed in [0, top]
    past F_T (v = 0 as 1e-9 m/s), then bisection against the last one below."""
    def force(v):
        return drift_controlled_peak_force(a_r, a_n, region.mass, region.stiffness, *GAINS,
                                           max(v, 1e-9), drift)
    limit = force_limit(region)
    speeds = np.linspace(0.0, top, grid + 1)
    above = [v for v in speeds if force(v) > limit]
    if not above:
        return math.inf
    hi = above[0]
    if hi == 0.0:
        return 0.0
    lo = hi - top / grid
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if force(mid) > limit else (mid, hi)
    return hi


@pytest.mark.parametrize("a_r, a_n, region, drift", [
    (1 / 3.0, 0.0, "chest", 0.5), (0.2, 0.15, "abdomen", 1.5), (2.0, 0.0, "hands_fingers", 4.0),
    (0.02, 0.01, "back_shoulders", 0.8), (0.2, 0.15, "abdomen", 0.0), (1.0, 0.3, "face", 0.0),
    (0.05, 0.02, "thighs_knees", -0.3), (0.2, 0.15, "abdomen", -5.0),
    (0.2, 0.15, "abdomen", 12.0), (0.5, 0.2, "face", 40.0)])
def test_lowest_unsafe_speed_is_the_brute_force_one(a_r, a_n, region, drift, body):
    """b > 0 (v* below the frozen v_max/κ), b = 0 (v* = v_max/κ), b < 0 (above it), and a
    drift strong enough to pass F_T alone (v* = 0: no speed is safe)."""
    r = body.region(region)
    iso = force_limit(r) * math.sqrt(1.0 / r.mass + a_r + a_n) / math.sqrt(r.stiffness)   # v_max
    got = permissible_speed(a_r, a_n, r.mass, r.stiffness, *GAINS, drift, force_limit(r))
    reference = brute_force_speed(a_r, a_n, r, drift, 2.0 * iso)
    if reference == 0.0:
        assert got == 0.0
        assert drift_controlled_peak_force(a_r, a_n, r.mass, r.stiffness, *GAINS, 1e-9,
                                           drift) > force_limit(r)
    else:
        assert got == pytest.approx(reference, rel=1e-9)
        assert got <= reference * (1 + 1e-12)            # never above: conservative
    kappa_speed = force_limit(r) / drift_controlled_peak_force(a_r, a_n, r.mass, r.stiffness,
                                                                *GAINS, 1.0, 0.0)
    if drift > 0.0:
        assert got < kappa_speed
    elif drift < 0.0:
        assert got > kappa_speed
    else:
        assert got == pytest.approx(kappa_speed, rel=1e-9)


@pytest.mark.parametrize("beta", [-40.0, -3.0, -0.2, 0.0, 0.3, 2.0, 25.0])
def test_peak_on_the_unit_responses_is_the_propagated_peak(beta, body):
    """One speed on the two stored responses (ω_e p = v p_v + c p_b, c = vβ) against the
    propagation of that speed's own state (``peak_kernel``)."""
    r = body.region("chest")
    a_r, a_n, v = 0.3, 0.1, 0.25
    coefficients, P, h, substeps = propagator(a_r, a_n, r.mass, r.stiffness, *GAINS)
    speed, drift = responses(int(HORIZON_PERIODS * SAMPLES_PER_PERIOD) * substeps)
    peak, filled = response_peak(speed, drift, P, 0, coefficients, h, substeps, v, v * beta)
    assert 0 < filled < speed.shape[0]
    reference = peak_kernel(a_r, a_n, r.mass, r.stiffness, *GAINS, beta)[0]
    assert peak == pytest.approx(v * reference, rel=1e-11, abs=1e-15)


def _low_limit_body_model(tmp_path, region, max_force):
    """The package's body model with ``region``'s F_s set to ``max_force`` [N]."""
    doc = yaml.safe_load(resources.config_path(BODY_MODEL_FILE).read_text())
    for entry in doc["regions"]:
        if entry["name"] == region:
            entry["max_force"] = max_force
    path = tmp_path / "body_model.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_governor_stops_the_path_where_the_drift_alone_passes_the_limit(tmp_path):
    """A 4 s lap; at t₀ = 1.2 s a face appears 0.15 m from the path along its acceleration, with
    F_T so low (0.05 N) that the arm's own drift toward it passes F_T: the monitor publishes
    v_max = 0 and speed_ratio ±∞ (receding) there, the governor's target is exactly σ* = 0 (the
    ISO v_max, tiny but > 0, would give σ* = V/a > 0), σ falls below 0.5 % within 0.4 s, the
    approach stays within v_max, and no torque, σ or published value is NaN."""
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    config = ControllerConfig.from_parameters({
        **params, "objective": "none", "human_body_region": "face",
        "speed_governor": "iso_ts_15066", "pfl_distance": 0.6, "trajectory.duration": 4.0,
        "body_model_file": str(_low_limit_body_model(tmp_path, "face", 0.05))})
    model = ArmModel()
    start = 1.2
    x, _, x_second = ClosedCurve(model.tip_position(np.array(PAPER_Q0)),
                                 np.array(config.trajectory["amplitudes"]), 4.0).sample(start + 0.03)
    face = x + 0.15 * x_second / np.linalg.norm(x_second)
    session, sim = ControlSession(model, config), ArmSimulator(model, np.array(PAPER_Q0))
    zero_limit = zero_target = 0
    sigma_after, excess_after = [], []
    for k in range(int(round((start + 0.4) * 1000))):
        t = k / 1000.0
        step = session.step(sim.q, sim.qd, t, human=face if t >= start else None)
        out = step.output
        assert np.all(np.isfinite(out.tau)) and math.isfinite(step.speed_scaling), k
        contact = step.contact
        if contact is not None:
            assert not np.any(np.isnan(contact.values)), (k, contact.values)
            if contact.permissible_speed == 0.0:
                zero_limit += 1
                sign = -1.0 if contact.approach_speed < 0.0 else 1.0
                assert contact.speed_ratio == sign * math.inf
                assert math.isfinite(contact.predicted_force_controlled)
                zero_target += step.governor.target == 0.0
        if t >= start + 0.3:                  # σ falls from 1 at most at the follower's rate
            sigma_after.append(step.speed_scaling)
            if contact is not None:
                excess_after.append(contact.approach_speed - contact.permissible_speed)
        sim.step(out.tau, 1e-3)
    assert zero_limit > 0 and zero_target > 0, (zero_limit, zero_target)
    # the stop: σ near 0 once the drift alone passed F_T; then the drift (∝ σ²) has faded, and σ
    # moves only where the pair recedes (σ* = 1 for a receding path, at most the joint speeds'
    # σ_q) or within the (tiny) finite v_max: the approach never passes v_max
    assert min(sigma_after) < 0.005 and max(sigma_after) < 0.2, (min(sigma_after), max(sigma_after))
    assert max(excess_after) <= 1e-3, max(excess_after)

"""The oracle (pfl_bench/oracle.py) against brute force on a tiny case: its IK samples lie on
the self-motion manifold within the joint limits; σ*(q) against an independent computation
(the approach speed as the central difference of coal's distance along the path's joint
velocity numpy.linalg.pinv(J)x′, v_max from the body model); σ_best as the maximum over the
postures; T_best as the sum over the path times."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pfl_brute_force import brute_scaling  # noqa: E402
from lwa4_posture_control.pfl_bench.oracle import Oracle, lap_time, path_times
from lwa4_posture_control.pfl_bench.scenario import load_suite

TAUS = (0.75, 2.6)       # s: the swing approaches the first face, then the second


@pytest.fixture(scope="module")
def oracle(model):
    scenario = next(s for s in load_suite() if s.name == "face_beside_wide_swing")
    return Oracle(scenario, model)


def _brute_sigma(oracle, q, tau):
    return brute_scaling(oracle, q, tau)[0]


def test_samples_on_the_self_motion_manifold(oracle):
    rng = np.random.default_rng(3)
    limits = oracle.model.limits
    for tau, q_ref in zip(TAUS, oracle.reference_postures(TAUS)):
        x_d = oracle.trajectory.sample(tau)[0]
        samples = oracle.postures(tau, q_ref, 20, rng)
        assert len(samples) >= 10
        for q in samples:
            np.testing.assert_allclose(oracle.model.tip_position(q), x_d, atol=1e-9)
            assert np.all(q >= limits.lower) and np.all(q <= limits.upper)
        spread = np.ptp(np.array(samples), axis=0)
        assert spread.max() > 1.0, "the samples must cover the manifold, not one posture"


def test_sigma_and_its_maximum_against_brute_force(oracle):
    rng = np.random.default_rng(4)
    for tau, q_ref in zip(TAUS, oracle.reference_postures(TAUS)):
        samples = oracle.postures(tau, q_ref, 12, rng)
        brute = [_brute_sigma(oracle, q, tau) for q in samples]
        mine = [oracle.sigma(q, tau)[0] for q in samples]
        np.testing.assert_allclose(mine, brute, rtol=1e-5)
        assert min(brute) < 1.0, "the tiny case must bind somewhere"
        admissible = [s for s, q in zip(brute, samples) if oracle.sigma(q, tau)[1] > 0]
        top, count = oracle.best_over(tau, samples)
        assert count == len(admissible)
        assert top == pytest.approx(max(admissible), rel=1e-5)


def test_best_lap_time_is_the_sum_over_path_times(oracle):
    taus = path_times(oracle.lap, 4)
    result = oracle.best(taus, samples=6, seed=1)
    sigma = np.array(result["sigma_best"])
    assert np.all(sigma >= np.array(result["sigma_reference"]) - 1e-12)
    assert lap_time(sigma, oracle.lap) == pytest.approx(np.sum(oracle.lap / 4 / sigma))
    assert lap_time(np.ones(4), oracle.lap) == pytest.approx(oracle.lap)
    assert lap_time(sigma, oracle.lap) >= oracle.lap

"""Lockstep closed loop over DDS: sim_arm + posture_controller processes reproduce the
offline runner (core.offline.experiment.run_experiment) and each other.

The trajectory is captured by sim_arm's ``state_log`` parameter (an .npz written at exit:
one row per control step, the offline log layout), so no DDS message can be missed by the
test itself. No human_publisher: u = default_direction [1, 0, 0], as offline.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import domain_id, start_node, stop_process  # noqa: E402

from lwa4_posture_control.core.offline.experiment import preset, run_experiment  # noqa: E402

DURATION = 1.0  # simulated s


def _lockstep_run(tmp_path: Path, name: str, params_file=None, env=None,
                  duration: float = DURATION) -> dict:
    """One lockstep run of ``duration`` s: sim_arm's state log (``params_file``: both nodes'
    parameter file, e.g. a robot's; ``env``: extra environment)."""
    log = tmp_path / f"{name}.npz"
    # a generous wall-clock command timeout: a loaded machine must not brake the run
    sim = start_node("sim_arm", {"mode": "lockstep", "duration": duration, "state_log": str(log),
                                 "command_timeout": 5.0, "wait_for_subscribers": 1},
                     params_file=params_file, domain=domain_id(), env=env, log_dir=tmp_path / name)
    controller = start_node("posture_controller", params_file=params_file, domain=domain_id(),
                            env=env, log_dir=tmp_path / name)
    try:
        code = sim.wait(90)
    finally:
        stop_process(sim)
        stop_process(controller)
    assert code == 0, sim.output() + controller.output()
    assert "timeouts 0" in sim.stderr and "stale 0" in sim.stderr, sim.output()
    return dict(np.load(log))


@pytest.fixture(scope="module")
def offline():
    return run_experiment(preset("default", duration=DURATION))


def test_lockstep_over_dds_reproduces_offline_runner_and_itself(tmp_path, offline):
    first = _lockstep_run(tmp_path, "first")
    second = _lockstep_run(tmp_path, "second")
    steps = offline["q"].shape[0]
    assert first["q"].shape == second["q"].shape == (steps, 7)
    np.testing.assert_array_equal(first["t"], offline["t"])
    np.testing.assert_array_equal(first["q"], second["q"])
    np.testing.assert_array_equal(first["qd"], second["qd"])
    assert np.abs(first["q"] - offline["q"]).max() <= 1e-9
    assert np.abs(first["qd"] - offline["qd"]).max() <= 1e-6
    # the arm did move (the check is not vacuous)
    assert np.abs(first["q"][-1] - first["q"][0]).max() > 1e-4

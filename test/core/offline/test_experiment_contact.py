"""Offline runs with a person (core/offline/experiment.py, ``lwa4 experiment --human``): the contact
log keys of the interface contract (docs/design.md), recomputed from the logged joint states by a fresh monitor,
the lap time option, and one-line errors for bad options."""

import json
from dataclasses import replace

import numpy as np
import pytest

from lwa4_posture_control.app.cli import main
from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.safety.contact_motion import commanded_acceleration
from lwa4_posture_control.core.safety.controlled_contact import ControlledPrediction
from lwa4_posture_control.core.offline.experiment import (CONTACT_LOG_KEYS, log_metrics, preset,
                                                          run_experiment)
from lwa4_posture_control.errors import InvalidInput

HUMAN = (0.0, -0.45, 0.6)


@pytest.fixture(scope="module")
def contact_log(model):
    config = preset("default", duration=0.6, human=HUMAN, body_region="hands_fingers", path_duration=6.0)
    config = replace(config, controller=config.controller.with_changes(objective_point="contact"))
    return run_experiment(config, model)


def test_contact_keys_and_shapes(contact_log):
    steps = contact_log["t"].size
    for key in CONTACT_LOG_KEYS:
        assert contact_log[key].shape[0] == steps, key
    assert contact_log["contact_point"].shape == (steps, 3) and contact_log["body_point"].shape == (steps, 3)
    assert str(contact_log["body_region"]) == "hands_fingers"
    assert list(contact_log["contact_link_names"]) == [f"arm_{i}_link" for i in range(1, 8)]
    assert np.all(contact_log["contact_link"] >= 0) and np.all(np.isfinite(contact_log["contact_distance"]))
    assert contact_log["safety_factor"].shape == ()


def test_logged_contact_equals_a_recomputation_from_the_logged_states(model, contact_log):
    config = ControllerConfig.from_parameters({})     # the run's gains and pfl_distance
    monitor = ContactMonitor(model, load_body_model(),
                             ControlledPrediction.of(config.gains, config.pfl_distance))
    person = BodyPoints.single(HUMAN, 0.15, "hands_fingers")
    # the session's commanded ẍ_d (the motion terms' q̈₀), from the last three x_d
    x_d, t = contact_log["x_desired"], contact_log["t"]
    for k in (0, 123, 599):
        monitor.command(commanded_acceleration(x_d[k - 2:k + 1], t[k - 2:k + 1]) if k >= 2
                        else np.zeros(3))
        c = monitor.evaluate(model.state(contact_log["q"][k], contact_log["qd"][k]), person)
        assert contact_log["contact_distance"][k] == pytest.approx(c.distance, abs=1e-12)
        assert contact_log["contact_point"][k] == pytest.approx(c.contact_point, abs=1e-12)
        assert contact_log["contact_link_names"][contact_log["contact_link"][k]] == c.link_name
        for key in ("reflected_mass", "approach_speed", "permissible_speed", "predicted_force", "speed_ratio",
                    "predicted_force_controlled"):
            assert contact_log[key][k] == pytest.approx(getattr(c, key), rel=1e-12, abs=1e-15), key


def test_contact_metrics(model, contact_log):
    metrics = log_metrics(contact_log, model)
    k = int(np.argmin(contact_log["contact_distance"]))
    assert metrics["min_distance_m"] == contact_log["contact_distance"][k]
    assert metrics["closest_link"] == contact_log["contact_link_names"][contact_log["contact_link"][k]]
    assert metrics["min_permissible_speed"] == contact_log["permissible_speed"].min()
    assert metrics["max_speed_ratio"] == contact_log["speed_ratio"].max()
    assert metrics["time_speed_ratio_above_1_s"] == 0.001 * np.count_nonzero(contact_log["speed_ratio"] > 1)


def test_path_duration_sets_the_lap_time(model):
    log = run_experiment(preset("default", duration=2.2, path_duration=2.0,
                                controller=preset("default").controller.with_changes(objective="none")), model)
    start, lap = log["x_desired"][0], log["x_desired"][2000]
    assert np.linalg.norm(lap - start) < 1e-9 and np.linalg.norm(log["x_desired"][1000] - start) > 0.01
    assert "contact_distance" not in log          # no person: the paper's log, unchanged


@pytest.mark.parametrize("changes, message", [
    ({"human": (np.nan, 0.0, 0.0)}, "human must be finite"),
    ({"human": (2e3, 0.0, 0.0)}, "within 1000 m"),
    ({"path_duration": -1.0}, "path_duration must be > 0"),
    ({"body_region": "nose"}, "unknown body region 'nose'"),
])
def test_bad_experiment_settings(changes, message):
    with pytest.raises(InvalidInput, match=message):
        preset("default", **changes)


def test_cli_with_a_person_writes_the_contact_log(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiment", "--out", str(out), "--duration", "0.2", "--objective", "minimize_effective_mass",
                 "--human", *map(str, HUMAN), "--body-region", "face", "--objective-point", "contact",
                 "--path-duration", "8"]) == 0
    printed = capsys.readouterr().out
    assert "min v_max" in printed and "face" in printed and "not a certified safety function" in printed
    with np.load(out / "minimize_effective_mass" / "log.npz") as log:
        assert set(CONTACT_LOG_KEYS) <= set(log.files) and str(log["body_region"]) == "face"
    metrics = json.loads((out / "metrics.json").read_text())["minimize_effective_mass"]
    assert {"min_distance_m", "min_permissible_speed", "max_speed_ratio"} <= set(metrics)


@pytest.mark.parametrize("args, message", [
    (["--human", "0", "0", "0.5", "--body-region", "nose"], "unknown body region 'nose'"),
    (["--objective-point", "contact"], "--objective-point contact needs a person"),
    (["--body-region", "face"], "--body-region needs a person"),
    (["--path-duration", "0"], "path_duration must be > 0"),
])
def test_cli_bad_person_options_give_one_line(tmp_path, capsys, args, message):
    assert main(["experiment", "--out", str(tmp_path / "x"), "--duration", "0.1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err

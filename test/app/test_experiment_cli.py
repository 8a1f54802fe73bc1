"""`lwa4 experiment`: outputs of the interface contract (docs/design.md)."""

import json

import numpy as np

from lwa4_posture_control.app.cli import main

KEYS = ("max_tip_error_m", "rms_tip_error_m", "max_subtask_error_after_2s", "objective_start",
        "objective_end", "max_speed_fraction")


def test_experiment_writes_logs_and_metrics(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["experiment", "--out", str(out), "--duration", "0.3", "--objective",
                 "minimize_force", "none"]) == 0
    printed = capsys.readouterr().out
    assert "max tip error [mm]" in printed and "minimize_force" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("minimize_force", "none"):
        assert all(k in metrics[name] for k in KEYS)
        with np.load(out / name / "log.npz") as log:
            assert log["q"].shape == (300, 7) and log["tau"].shape == (300, 7)
            assert {"t", "qd", "x", "x_desired", "u", "objective", "e_N", "dt", "joint_names"} <= set(log.files)


def test_experiment_paper_preset_rate(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["experiment", "--out", str(out), "--preset", "paper", "--duration", "0.5",
                 "--objective", "maximize_force"]) == 0
    with np.load(out / "maximize_force" / "log.npz") as log:
        assert log["t"].size == 50 and float(log["dt"]) == 0.01
    assert "100 Hz, paper compensation" in capsys.readouterr().out


def test_bad_options_give_one_line_errors(tmp_path, capsys):
    assert main(["experiment", "--out", str(tmp_path), "--rate", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "rate" in err[0]
    assert main(["experiment", "--out", str(tmp_path), "--rate", "300"]) == 2   # 3.33 ms ≠ k·1 ms
    assert "physics steps" in capsys.readouterr().err

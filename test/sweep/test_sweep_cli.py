"""`lwa4 sweep` as a user runs it: against a running scheduler (--scheduler), a row equal to a
serial `lwa4 experiment` of the same settings, figures and the summary line; bad scenario
files, an unreachable scheduler and a changed spec give one line and exit 2."""

import json
import math
import socket

import pyarrow.parquet as pq
import pytest
import yaml

from lwa4_posture_control.app.cli import main
from lwa4_posture_control.resources import config_path
from lwa4_posture_control.sweep.scenario import CONTRACT_METRICS, METRICS

SPEC = {"duration": 0.25, "path_duration": 20.0, "objectives": ["none", "minimize_force"],
        "human": {"body_region": "lower_arms_wrists", "x": [-0.7, -0.4], "y": 0.2, "z": 0.8}}
def _write(path, doc):
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc))
    return path


def _one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope="module")
def cli_sweep(client, tmp_path_factory):
    """`lwa4 sweep` of SPEC on the test cluster's scheduler."""
    root = tmp_path_factory.mktemp("cli")
    spec_file = _write(root / "spec.yaml", SPEC)
    out = root / "out"
    code = main(["sweep", "--out", str(out), "--scenarios", str(spec_file),
                 "--scheduler", client.scheduler.address])
    return code, out, spec_file


def test_sweep_on_a_running_scheduler_writes_results_and_figures(cli_sweep, capsys):
    code, out, _ = cli_sweep
    assert code == 0
    table = pq.read_table(out / "results.parquet")
    assert len(table) == 4 and set(table.column("status").to_pylist()) == {"ok"}
    for name in ("map_min_permissible_speed", "map_max_speed_ratio_near", "map_max_speed_ratio",
                 "map_completion_time_s",
                 "difference_min_permissible_speed"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000


def test_a_row_equals_a_serial_lwa4_experiment_run(client, tmp_path, capsys):
    """A governed lap at the contact point with a params file: every result column that
    metrics.json also has is the same float, bit for bit (the lap time included)."""
    params = str(config_path("pfl_scenario.yaml"))   # the governor scenario's wide lap
    # the 3 s lap needs the joints beyond their limits: the governor slows it to ~4.4 s
    spec = {"duration": 5.0, "path_duration": 3.0, "governor": "iso_ts_15066", "params": params,
            "objective_point": "contact", "objectives": ["minimize_force"],
            "human": {"body_region": "face", "x": -0.7, "y": 0.2, "z": 0.8}}
    out = tmp_path / "sweep"
    assert main(["sweep", "--out", str(out), "--scenarios", str(_write(tmp_path / "s.yaml", spec)),
                 "--scheduler", client.scheduler.address, "--no-figures"]) == 0
    (row,) = pq.read_table(out / "results.parquet").to_pylist()
    assert row["status"] == "ok", row["error"]
    assert main(["experiment", "--out", str(tmp_path / "serial"), "--objective", "minimize_force",
                 "--duration", "5.0", "--path-duration", "3.0", "--governor", "iso_ts_15066",
                 "--params", params,
                 "--objective-point", "contact", "--human", "-0.7", "0.2", "0.8",
                 "--body-region", "face"]) == 0
    serial = json.loads((tmp_path / "serial" / "metrics.json").read_text())["minimize_force"]
    serial["completion_time_s"] = serial.pop("lap_time_s")
    compared = sorted(set(METRICS) & set(serial))
    assert set(CONTRACT_METRICS) - {"wall_s"} <= set(compared)
    assert math.isfinite(row["completion_time_s"]) and math.isfinite(row["min_permissible_speed"])
    assert {key: row[key] for key in compared} == {key: serial[key] for key in compared}


def test_a_rerun_of_the_command_resumes_and_a_changed_spec_is_refused(cli_sweep, client,
                                                                      tmp_path, capsys):
    _, out, spec_file = cli_sweep
    # the real command in its own process (no Dask client around): no cluster is started
    import subprocess
    import sys
    from pathlib import Path
    rerun = subprocess.run([str(Path(sys.executable).with_name("lwa4")), "sweep", "--out", str(out),
                            "--scenarios", str(spec_file), "--no-figures"],
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert "nothing to run, no cluster started" in rerun.stdout
    assert "0 run now, 4 done before" in rerun.stdout
    changed = _write(tmp_path / "changed.yaml", {**SPEC, "duration": 0.5})
    assert main(["sweep", "--out", str(out), "--scenarios", str(changed),
                 "--scheduler", client.scheduler.address]) == 2
    assert "holds a different sweep" in _one_error_line(capsys)


BAD_FILES = {
    "unknown objective": ({**SPEC, "objectives": ["minimize_force", "fastest"]}, "objectives: unknown value 'fastest'"),
    "unknown region": ({**SPEC, "human": {**SPEC["human"], "body_region": "elbow"}}, "human.body_region: unknown value 'elbow'"),
    "empty grid (no objectives)": ({**SPEC, "objectives": []}, "empty grid"),
    "empty grid (no x)": ({**SPEC, "human": {**SPEC["human"], "x": []}}, "human.x: empty list"),
    "non-number": ({**SPEC, "human": {**SPEC["human"], "y": [0.1, "left"]}}, "human.y: expected a number, got 'left'"),
    "boolean": ({**SPEC, "duration": True}, "duration: expected a number, got True"),
    "not finite": ({**SPEC, "human": {**SPEC["human"], "z": float("nan")}}, "human.z: expected a finite number"),
    "non-positive": ({**SPEC, "path_duration": 0}, "path_duration: must be > 0"),
    "unknown key": ({**SPEC, "durations": 3}, "unknown key durations"),
    "unknown person key": ({**SPEC, "human": {**SPEC["human"], "w": [1]}}, "unknown key human.w"),
    "unknown governor": ({**SPEC, "governor": "fast"}, "governor: unknown value 'fast'"),
    "no person": ({k: v for k, v in SPEC.items() if k != "human"}, "human: expected a mapping"),
    "not a mapping": ("- 1\n- 2\n", "expected a mapping"),
    "not YAML": ("objectives: [a\n", "not valid YAML"),
    "a rate the simulator refuses": ({**SPEC, "rate": 300.0}, "physics steps"),
    "an absurd person position": ({**SPEC, "human": {**SPEC["human"], "x": [-0.5, 5000.0]}}, "scenario none at (5000, 0.2, 0.8) m: human must be within"),
    "missing params file": ({**SPEC, "params": "nowhere.yaml"}, "params "),
    "bad params file": ("params: bad_params.yaml\n" + yaml.safe_dump(SPEC), "parameter kp must be a finite number > 0"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_scenario_files_give_one_line_and_exit_2(case, tmp_path, capsys):
    doc, expected = BAD_FILES[case]
    _write(tmp_path / "bad_params.yaml", {"posture_controller": {"ros__parameters": {"kp": -1.0}}})
    spec_file = _write(tmp_path / "bad.yaml", doc)
    assert main(["sweep", "--out", str(tmp_path / "out"), "--scenarios", str(spec_file)]) == 2
    line = _one_error_line(capsys)
    assert line.startswith("lwa4 sweep: error: ") and expected in line, line
    assert not (tmp_path / "out").exists()   # refused before anything was written


def test_a_missing_scenario_file_gives_one_line_and_exit_2(tmp_path, capsys):
    assert main(["sweep", "--out", str(tmp_path / "out"), "--scenarios", str(tmp_path / "no.yaml")]) == 2
    assert "cannot read it" in _one_error_line(capsys)


def test_an_unreachable_scheduler_gives_one_line_and_exit_2(tmp_path, capsys):
    with socket.socket() as probe:          # a port on 127.0.0.1 that nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    spec_file = _write(tmp_path / "spec.yaml", SPEC)
    assert main(["sweep", "--out", str(tmp_path / "out"), "--scenarios", str(spec_file),
                 "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"]) == 2
    line = _one_error_line(capsys)
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect within 1 s" in line, line


def test_zero_workers_give_one_line_and_exit_2(tmp_path, capsys):
    spec_file = _write(tmp_path / "spec.yaml", SPEC)
    assert main(["sweep", "--out", str(tmp_path / "out"), "--scenarios", str(spec_file),
                 "--workers", "0"]) == 2
    assert "--workers must be >= 1" in _one_error_line(capsys)


def test_ctrl_c_on_a_local_cluster_keeps_the_rows_quietly_and_the_rerun_resumes(client, tmp_path):
    """A real SIGINT to the command's whole process group (what Ctrl-C in a terminal sends):
    exit 130 with one line, no worker tracebacks, finished rows kept, the rerun completes."""
    import glob
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from lwa4_posture_control.sweep.engine import run_sweep
    from lwa4_posture_control.sweep.spec import load_spec
    from lwa4_posture_control.sweep.store import ResultStore

    spec_file = _write(tmp_path / "spec.yaml", {**SPEC, "duration": 0.5,
                                                "human": {**SPEC["human"], "x": [-0.7, -0.8, -0.9, -1.0]}})
    out = tmp_path / "out"
    lwa4 = str(Path(sys.executable).with_name("lwa4"))
    # a shell may start a background job with SIGINT ignored: restore the default first
    proc = subprocess.Popen([lwa4, "sweep", "--out", str(out), "--scenarios", str(spec_file),
                             "--workers", "1", "--no-dashboard", "--no-figures"],
                            start_new_session=True, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 180
        while len(glob.glob(str(out / "scenarios" / "*.json"))) < 2:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no 2 finished scenarios within 180 s"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    kept = len(glob.glob(str(out / "scenarios" / "*.json")))
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stdout + stderr, stderr
    assert stderr.strip().splitlines() == [
        f"lwa4 sweep: interrupted; {kept} finished scenarios kept in {out / 'scenarios'}; "
        "rerun the same command to resume"]
    assert 2 <= kept < 8
    outcome = run_sweep(load_spec(spec_file), ResultStore(out), client)
    assert (outcome.skipped, outcome.ran, outcome.failed_total) == (kept, 8 - kept, 0)

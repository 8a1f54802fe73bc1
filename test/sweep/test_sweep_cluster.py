"""`lwa4 sweep --scheduler` against a separately started `dask scheduler` and `dask worker`
(as on a lab's cluster, here on 127.0.0.1): the workers import the installed package, load
the kernels through the plugin and the sweep completes."""

import json
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # test/: ros_helpers
from ros_helpers import start_command, stop_process, wait_until  # noqa: E402

from lwa4_posture_control.app.cli import main  # noqa: E402

DASK = str(Path(sys.executable).with_name("dask"))
START_TIMEOUT_S = 120.0
SPEC = """
duration: 0.2
objectives: [none, minimize_force]
human: {body_region: chest, x: -0.9, y: [0.0, 0.3], z: 0.9}
"""


@pytest.fixture
def dask_cluster(tmp_path):
    """(scheduler address, [processes]) of a `dask scheduler` + one `dask worker`."""
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = start_command([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                              "dask-scheduler", log_dir=tmp_path)
    processes = [scheduler]
    try:
        wait_until(lambda: scheduler_file.exists() and scheduler_file.stat().st_size > 0,
                   START_TIMEOUT_S, f"dask scheduler's address file ({scheduler.stderr[-500:]})")
        address = json.loads(scheduler_file.read_text())["address"]
        processes.append(start_command([DASK, "worker", address, "--host", "127.0.0.1",
                                        "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                       "dask-worker", log_dir=tmp_path))
        yield address, processes
    finally:
        for proc in reversed(processes):
            stop_process(proc, timeout=3.0)


def test_a_sweep_runs_on_separately_started_scheduler_and_worker(dask_cluster, tmp_path, capsys):
    address, processes = dask_cluster
    from distributed import Client
    with Client(address, timeout=30) as client:   # wait (bounded) for the worker to join
        client.wait_for_workers(1, timeout=START_TIMEOUT_S)
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(SPEC)
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), "--scenarios", str(spec_file), "--no-figures",
                 "--scheduler", address]) == 0, processes[-1].stderr[-2000:]
    assert f"4 scenarios on {address} with 1 worker" in capsys.readouterr().out
    table = pq.read_table(out / "results.parquet")
    assert table.column("status").to_pylist() == ["ok"] * 4

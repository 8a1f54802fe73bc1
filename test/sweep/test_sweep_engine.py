"""The sweep engine on a real 2-worker LocalCluster: completeness, resume, refusal of a changed
spec, failures recorded, a worker SIGKILLed mid-run, Ctrl-C keeps the finished rows, a local
worker's close is quiet."""

import asyncio
import os
import re
import signal
import threading
import time

import pyarrow.parquet as pq
import pytest

from lwa4_posture_control.errors import SweepError
from lwa4_posture_control.sweep.engine import WarmUpKernels, dask_client, run_sweep
from lwa4_posture_control.sweep.spec import parse_spec, scenario_id
from lwa4_posture_control.sweep.store import ResultStore

import sweep_helpers
from sweep_helpers import GRID

WAIT_S = 180.0   # bound of every wait on the cluster (a loaded 2-core machine is slow)


def _rows_by_id(table):
    return {row["scenario_id"]: row for row in table.to_pylist()}


def _same_values(a, b, ignore=("wall_s",)):
    """Rows equal bit for bit (NaN equal to NaN), the keys in ``ignore`` aside."""
    keys = set(a) - set(ignore)
    return keys == set(b) - set(ignore) and all(
        a[k] == b[k] or (isinstance(a[k], float) and a[k] != a[k] and b[k] != b[k]) for k in keys)


def _same_tables(a, b):
    rows_a, rows_b = a.to_pylist(), b.to_pylist()
    return len(rows_a) == len(rows_b) and all(_same_values(x, y, ignore=())
                                              for x, y in zip(rows_a, rows_b))


def _wait_until(condition, what):
    deadline = time.monotonic() + WAIT_S
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {WAIT_S:g} s waiting for {what}")
        time.sleep(0.05)


def test_every_scenario_is_in_the_results_once(clean_sweep, grid_spec):
    store, outcome, table = clean_sweep
    expected = [scenario_id(s) for s in grid_spec.scenarios()]
    assert len(expected) == 16 and len(set(expected)) == 16
    assert table.column("scenario_id").to_pylist() == expected     # grid order, each once
    assert set(table.column("status").to_pylist()) == {"ok"}, table.column("error").to_pylist()
    assert (outcome.total, outcome.skipped, outcome.ran, outcome.failed) == (16, 0, 16, 0)
    rows = table.to_pylist()
    for settings, row in zip(grid_spec.scenarios(), rows):
        assert {k: row[k] for k in settings} == settings
        assert row["max_tip_error_m"] > 0 and row["wall_s"] > 0


def test_every_worker_loaded_the_kernels_before_its_first_scenario(client, clean_sweep):
    plugins = client.run(lambda dask_worker: sorted(dask_worker.plugins))
    assert len(plugins) == 2
    assert all(WarmUpKernels.name in names for names in plugins.values()), plugins


def test_a_rerun_skips_everything_and_changes_nothing(client, clean_sweep, grid_spec):
    store, _, table = clean_sweep
    files = sorted(store.scenario_dir.glob("*.json"))
    before = {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in files}
    outcome = run_sweep(grid_spec, ResultStore(store.root), client)
    assert (outcome.skipped, outcome.ran) == (16, 0)
    assert {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in files} == before
    assert _same_tables(pq.read_table(store.results_path), table)


def test_a_changed_spec_is_refused(client, clean_sweep):
    store, _, _ = clean_sweep
    changed = parse_spec({**GRID, "duration": 0.3}, "changed")
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep(changed, ResultStore(store.root), client)


def test_failing_scenarios_are_recorded_and_the_others_go_on(client, clean_sweep, grid_spec,
                                                             tmp_path):
    ids = [scenario_id(s) for s in grid_spec.scenarios()]
    task = sweep_helpers.FailFor(raise_in_run=[ids[3]], raise_out_of_task=[ids[10]])
    store = ResultStore(tmp_path / "out")
    outcome = run_sweep(grid_spec, store, client, task=task)
    assert (outcome.failed, outcome.failed_total) == (2, 2)
    rows = _rows_by_id(pq.read_table(store.results_path))
    assert rows[ids[3]]["status"] == "failed"
    assert rows[ids[3]]["error"] == "InjectedFailure: injected in the run"
    assert rows[ids[10]]["status"] == "failed"
    assert rows[ids[10]]["error"] == "InjectedFailure: injected out of the task"
    assert rows[ids[3]]["max_tip_error_m"] != rows[ids[3]]["max_tip_error_m"]   # NaN
    clean = _rows_by_id(clean_sweep[2])
    for sid in set(ids) - {ids[3], ids[10]}:
        assert rows[sid]["status"] == "ok" and _same_values(rows[sid], clean[sid])


def test_a_worker_killed_mid_run_loses_nothing(client, clean_sweep, grid_spec, tmp_path):
    """SIGKILL one worker process while both are inside a scenario: Dask re-runs the lost
    scenario on a live worker and every row is the clean sweep's, bit for bit."""
    ids = [scenario_id(s) for s in grid_spec.scenarios()]
    release = tmp_path / "release"
    task = sweep_helpers.GatedTask(free_ids=ids[:3], release_file=release)
    store = ResultStore(tmp_path / "out")
    result = {}

    def sweep():
        try:
            result["outcome"] = run_sweep(grid_spec, store, client, task=task)
        except BaseException as exc:   # reported by the main thread
            result["error"] = exc

    thread = threading.Thread(target=sweep, daemon=True)
    thread.start()
    try:
        _wait_until(lambda: len(list(store.scenario_dir.glob("*.json"))) >= 3 or not thread.is_alive(),
                    "the three ungated scenarios")
        assert "error" not in result, result.get("error")
        # both workers now hold a gated scenario: kill one of them
        _wait_until(lambda: sum(bool(t) for t in client.processing().values()) == 2,
                    "both workers busy with a gated scenario")
        victim, pid = sorted(client.run(os.getpid).items())[0]
        assert client.processing()[victim], "the victim must be inside a scenario"
        os.kill(pid, signal.SIGKILL)
        _wait_until(lambda: victim not in client.scheduler_info()["workers"],
                    "the scheduler to notice the killed worker")
        assert len(list(store.scenario_dir.glob("*.json"))) == 3   # nothing gated finished yet
    finally:
        release.touch()
    thread.join(WAIT_S)
    assert not thread.is_alive(), f"sweep did not finish within {WAIT_S:g} s after the kill"
    assert "error" not in result, result.get("error")
    client.wait_for_workers(2, timeout=WAIT_S)   # the restarted worker is back for the next test
    table = pq.read_table(store.results_path)
    assert sorted(table.column("scenario_id").to_pylist()) == sorted(ids)   # each id once
    clean = _rows_by_id(clean_sweep[2])
    for sid, row in _rows_by_id(table).items():
        assert row["status"] == "ok", row["error"]
        assert _same_values(row, clean[sid])


def test_a_scenario_that_kills_every_worker_it_runs_on_is_recorded_as_failed(client, tmp_path):
    """Dask gives up on it after allowed_failures + 1 lost workers (KilledWorker); the
    sweep records it as failed and completes the other scenario."""
    spec = parse_spec({**GRID, "objectives": ["none"], "human": {**GRID["human"], "x": -0.6,
                                                                 "y": [0.0, 0.3], "z": 0.9}}, "two")
    killer, innocent = (scenario_id(s) for s in spec.scenarios())
    # both workers up (one may still be restarting after the test before), so the innocent
    # scenario runs beside the killer, not queued behind it on the worker about to die
    client.wait_for_workers(2, timeout=WAIT_S)
    scheduler = client.cluster.scheduler          # in this process: a LocalCluster
    allowed, scheduler.allowed_failures = scheduler.allowed_failures, 1   # 2 kills, not 4
    try:
        store = ResultStore(tmp_path / "out")
        outcome = run_sweep(spec, store, client, task=sweep_helpers.KillWorkerFor([killer]))
    finally:
        scheduler.allowed_failures = allowed
    rows = _rows_by_id(pq.read_table(store.results_path))
    assert (outcome.ran, outcome.failed) == (2, 1)
    assert rows[killer]["status"] == "failed" and rows[killer]["error"].startswith("KilledWorker: ")
    assert rows[innocent]["status"] == "ok", rows[innocent]["error"]
    _wait_until(lambda: len(client.scheduler_info()["workers"]) == 2, "the nannies to restart the workers")


class _InterruptAfter:
    """A terminal-like progress stream that raises KeyboardInterrupt (Ctrl-C) at the first
    progress line counting at least ``n`` finished scenarios."""

    def __init__(self, n):
        self.n = n

    def isatty(self):
        return True

    def write(self, text):
        done = re.search(r"\] (\d+)/", text)
        if done and int(done.group(1)) >= self.n:
            raise KeyboardInterrupt

    def flush(self):
        pass


def test_ctrl_c_keeps_the_finished_rows_and_a_rerun_resumes(client, clean_sweep, grid_spec,
                                                            tmp_path):
    store = ResultStore(tmp_path / "out")
    with pytest.raises(KeyboardInterrupt):
        run_sweep(grid_spec, store, client, progress_stream=_InterruptAfter(4))
    kept = store.finished_ids()
    assert 4 <= len(kept) < 16 and not store.results_path.exists()
    outcome = run_sweep(grid_spec, ResultStore(store.root), client)
    assert outcome.skipped == len(kept) and outcome.ran == 16 - len(kept)
    clean = _rows_by_id(clean_sweep[2])
    table = pq.read_table(store.results_path)
    assert len(table) == 16
    assert all(_same_values(row, clean[row["scenario_id"]]) for row in table.to_pylist())


def _start_a_heartbeat_as_the_pool_closes(dask_worker):
    """Make this worker's close start a heartbeat just as it closes its connection pool:
    the race in which ``distributed`` logs "Failed to communicate with scheduler during
    heartbeat" with a ``CommClosedError`` traceback (seen once on CI after a Ctrl-C)."""
    close_pool = dask_worker.rpc.close

    async def close_mid_heartbeat():
        heartbeat = asyncio.ensure_future(dask_worker.heartbeat())
        await asyncio.sleep(0)
        await close_pool()
        await asyncio.wait([heartbeat])

    dask_worker.rpc.close = close_mid_heartbeat


def test_a_local_worker_closing_mid_heartbeat_prints_no_traceback(capfd):
    """The command's own shutdown of its local cluster is quiet even when a worker's
    heartbeat is cut by the worker's close (``LocalWorkerShutdown.teardown``)."""
    with dask_client(workers=1, dashboard=False) as client:
        assert len(client.run(_start_a_heartbeat_as_the_pool_closes)) == 1
        capfd.readouterr()
    err = capfd.readouterr().err
    assert "heartbeat" not in err and "Traceback" not in err, err

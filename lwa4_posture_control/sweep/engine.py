"""The Dask side of a sweep: the cluster, the workers' warm-up and the run loop.

Default: a ``distributed.LocalCluster`` on 127.0.0.1 with one single-threaded worker process
per core (the experiment is single-threaded Python + Pinocchio; processes, not threads, avoid
the GIL), the dashboard on 127.0.0.1. With ``scheduler`` given, an existing cluster
(``dask scheduler`` + ``dask worker ADDRESS`` on each machine with the package installed).

Every worker loads the compiled kernels once, before its first scenario (``WarmUpKernels``,
also on workers that join or restart later). The client submits one task per scenario still
to run and writes each row as it arrives, so the output directory lives where the command
runs, workers need no shared file system, and Ctrl-C keeps every finished row. A worker lost
mid-task (killed, crashed) makes the scheduler run its tasks elsewhere; a task whose workers
keep dying is recorded as failed (``distributed.KilledWorker``) and the others go on.
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import uuid
from contextlib import contextmanager
from dataclasses import dataclass

from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import SweepError
from .progress_bar import ProgressBar
from .scenario import describe_error, failed_row, scenario_task
from .spec import SweepSpec, scenario_id
from .store import ResultStore

LOCAL_HOST = "127.0.0.1"
DASHBOARD_ADDRESS = f"{LOCAL_HOST}:8787"   # taken: distributed picks a free port
CONNECT_TIMEOUT_S = 10.0


def default_worker_count() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class WarmUpKernels(WorkerPlugin):
    """Loads (or compiles, on a fresh machine) the numba kernels when a worker starts."""

    name = "lwa4-warm-up-kernels"

    async def setup(self, worker) -> None:
        from ..core.offline.warmup import warm_up
        # In a thread: a first compile takes tens of seconds and the worker's event loop
        # must keep answering the scheduler meanwhile.
        await asyncio.to_thread(warm_up)


class LocalWorkerShutdown(WorkerPlugin):
    """A local worker is the command's: the command alone shuts it down, and quietly.

    - The worker ignores SIGINT. Ctrl-C in a terminal reaches the whole process group, and
      the command, not each worker, closes the local cluster (otherwise every worker prints
      a KeyboardInterrupt traceback).
    - From its own close on, the worker logs only CRITICAL records. A heartbeat in flight
      when the worker closes its connections fails with ``CommClosedError``, which
      ``distributed`` logs as an ERROR with a traceback; during a close it is expected, not
      an error. Dask removes the plugins (``teardown``) before it closes the connections.

    Not used on a remote cluster, whose workers belong to their own terminals."""

    name = "lwa4-local-worker-shutdown"

    def setup(self, worker) -> None:
        import threading
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    def teardown(self, worker) -> None:
        logging.getLogger("distributed").setLevel(logging.CRITICAL)


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                dashboard: bool = True, connect_timeout: float = CONNECT_TIMEOUT_S,
                quiet: bool = True):
    """A connected ``Client`` with ``WarmUpKernels`` registered; closes what it started.

    Raises:
        SweepError: the scheduler cannot be reached within ``connect_timeout`` [s], or
            ``workers`` < 1.
    """
    if quiet:
        for name in ("distributed", "tornado", "bokeh"):
            logging.getLogger(name).setLevel(logging.ERROR)
    cluster = None
    if scheduler is None:
        workers = default_worker_count() if workers is None else workers
        if workers < 1:
            raise SweepError(f"--workers must be >= 1, got {workers}")
        # The scheduler always serves HTTP (health, metrics): without the dashboard on a free
        # port, so parallel sweeps and tests never compete for 8787.
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host=LOCAL_HOST,
                               dashboard_address=DASHBOARD_ADDRESS if dashboard else f"{LOCAL_HOST}:0",
                               scheduler_kwargs={"dashboard": dashboard},
                               silence_logs=logging.ERROR if quiet else logging.WARNING)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SweepError(f"--scheduler {scheduler}: cannot connect within "
                             f"{connect_timeout:g} s ({reason})") from None
    try:
        if cluster is not None:
            client.register_plugin(LocalWorkerShutdown())
        client.register_plugin(WarmUpKernels())
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def dashboard_link(client: Client) -> str | None:
    """The dashboard's address when the scheduler serves one (its HTTP server may run
    without the dashboard: ask only where one was wanted)."""
    try:
        info = client.scheduler_info()
        port = info.get("services", {}).get("dashboard")
    except Exception:   # an old or restricted scheduler: say nothing rather than guess
        return None
    return client.dashboard_link if port else None


@dataclass
class SweepOutcome:
    """What one ``run_sweep`` call did: scenarios in the spec, skipped (done before), run
    now, failed now, failed in all (including earlier runs)."""

    total: int
    skipped: int
    ran: int
    failed: int
    failed_total: int


def run_sweep(spec: SweepSpec, store: ResultStore, client: Client | None, task=scenario_task,
              progress_stream=None) -> SweepOutcome:
    """Run every scenario of ``spec`` that has no row yet in ``store`` and write
    ``results.parquet``. ``task(settings) -> row`` runs on the workers (a pure function);
    ``client`` may be None when every scenario has its row already.
    The progress bar goes to ``progress_stream`` (default stderr) when it is a terminal.

    On KeyboardInterrupt the pending tasks are cancelled, the rows written so far stay, and
    the interrupt propagates (a rerun resumes).
    """
    store.claim(spec.canonical())
    scenarios = spec.scenarios()
    ids = [scenario_id(settings) for settings in scenarios]
    done_before = store.finished_ids() & set(ids)
    todo = [(sid, settings) for sid, settings in zip(ids, scenarios) if sid not in done_before]
    if todo and client is None:
        raise SweepError(f"{len(todo)} scenarios still to run and no Dask client given")
    progress = ProgressBar(len(ids), already=len(done_before), stream=progress_stream)
    run_token = uuid.uuid4().hex[:8]   # fresh keys: never collide with a cancelled run's
    futures = {client.submit(task, settings, key=f"lwa4-scenario-{sid}-{run_token}"): settings
               for sid, settings in todo}
    failed = 0
    try:
        for future in as_completed(futures) if futures else ():   # as_completed needs a client
            settings = futures[future]
            try:
                row = future.result()
            except Exception as exc:   # the worker was lost too often, or the task could not run
                row = failed_row(settings, describe_error(exc))
            store.write_row(row)
            future.release()
            failed += row["status"] != "ok"
            progress.update(row["status"] != "ok")
    except KeyboardInterrupt:
        # A result in flight for a key cancelled here makes a local scheduler log "Couldn't
        # gather keys … forgotten" at ERROR: expected during a cancel, so not shown.
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        client.cancel(list(futures))
        raise
    finally:
        progress.close()
    table = store.write_results(ids)
    failed_total = sum(status != "ok" for status in table.column("status").to_pylist())
    return SweepOutcome(len(ids), len(done_before), len(todo), failed, failed_total)

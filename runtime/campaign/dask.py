"""The Dask executor: batches of runs on a distributed cluster, rows handed back as they finish.

Only this module imports ``distributed``, and only when a cluster is used.
Tasks are batches of :func:`.local.run_batch` submitted with ``client.map``
under keys that name their runs and hash their specs (so two campaigns on one
client never share a result), with ``retries`` for a batch whose task
raises.  A worker that dies takes its batches with it and the scheduler
runs them again elsewhere; their rows arrive once, since each key has one
result.
"""
from __future__ import annotations

import hashlib
import math
import pickle
from contextlib import contextmanager

from mmgen.runtime.campaign.local import run_batch
from mmgen.runtime.campaign.schema import error_row


def batches(todo, workers: int, batch_size: int | None = None) -> list:
    """Split the runs into batches, in order; ``batch_size`` fixes their size.

    By default the sizes shrink (guided self-scheduling): each batch takes
    1/(2 x workers) of the runs still unassigned, at most 64 and at least 1.
    Early batches are large, so per-task costs (Dask, one part file each)
    stay small; the last ones are single runs, so a worker that finishes
    early finds work until the end instead of idling while the other
    finishes a large last batch.  The scheduler hands tasks out in
    submission order, largest first.
    """
    if batch_size is not None:
        return [todo[k:k + batch_size] for k in range(0, len(todo), batch_size)]
    groups, start, share = [], 0, 2 * max(1, workers)
    while start < len(todo):
        size = max(1, min(64, math.ceil((len(todo) - start) / share)))
        groups.append(todo[start:start + size])
        start += size
    return groups


def batch_key(batch) -> str:
    digest = hashlib.sha256(pickle.dumps([(s.run_id, s) for s in batch])).hexdigest()[:12]
    first, last = batch[0].run_id, batch[-1].run_id
    return f"mmgen-runs-{first}-{last}-{digest}"


def run_on_client(todo, client, on_rows, *, batch_size: int | None = None, retries: int = 2,
                  solver_output=None) -> None:
    """Run ``todo`` on ``client``'s cluster; ``on_rows(rows)`` is called in this thread per finished batch."""
    from distributed import KilledWorker, as_completed

    workers = max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()))
    groups = batches(todo, workers, batch_size)
    keys = [batch_key(g) for g in groups]
    by_key = dict(zip(keys, groups))
    futures = client.map(run_batch, groups, key=keys, retries=retries, solver_output=solver_output)
    try:
        # on this client's loop: as_completed would otherwise look for a default client, which a
        # Client(..., set_as_default=False) is not (and another one may be)
        for future in as_completed(futures, loop=client.loop):
            try:
                rows = future.result()
            except KilledWorker as exc:
                # the batch took down a worker each time it ran: its runs are error rows
                rows = [error_row(spec, f"KilledWorker: a worker died each time this run's batch ran ({exc})",
                                  0.0, "") for spec in by_key[future.key]]
            on_rows(rows)
            future.release()
    finally:
        # interrupted or failed: nothing left running for rows nobody will store
        client.cancel([f for f in futures if not f.done()])


def dashboard_address(client) -> str | None:
    try:
        return client.dashboard_link
    except Exception:                       # noqa: BLE001 - a scheduler without a dashboard
        return None


def _ignore_interrupts() -> None:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def local_cluster(workers: int, threads_per_worker: int = 1, dashboard: str = ":0"):
    """A client of a new LocalCluster: ``workers`` processes of one thread each (one per core).

    Ctrl-C in a terminal reaches every process of the foreground group: the
    workers ignore it (started with SIGINT ignored, which a spawned
    interpreter keeps, and a worker plugin does the same in workers that
    are restarted later), so that only this process reacts, stores what
    it has and closes the cluster, with no traceback from the workers.
    """
    import signal

    from distributed import Client, LocalCluster
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "mmgen-ignore-sigint"

        def setup(self, worker):
            _ignore_interrupts()

    previous = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker, processes=True,
                               dashboard_address=dashboard, silence_logs=50)
    finally:
        signal.signal(signal.SIGINT, previous)
    client = Client(cluster)
    try:
        client.register_plugin(IgnoreInterrupts())
        yield client
    finally:
        client.close()
        cluster.close()


@contextmanager
def connect(address: str):
    """A client of an existing scheduler (``dask scheduler`` / dask-jobqueue)."""
    from distributed import Client

    client = Client(address, timeout="20s")
    try:
        yield client
    finally:
        client.close()

"""The Dask cluster side of :func:`eadrc.analysis.robust.robust`: the batches on a local cluster or an existing
scheduler, handed back in index order, and the watch that says when a worker is lost (:data:`WORKER_LOST`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ...design import InputError
from .montecarlo import RobustJob, RobustSample, _sample, run_batch

__all__ = ["WORKER_LOST"]


WORKER_LOST = ("Dask worker {address} was lost during the run: its tasks are re-run on the other workers (the "
               "result does not change)")
"""The ``on_warning`` line of :func:`robust` for a worker of the cluster that left during the run."""


class _WorkerWatch:
    """The cluster's workers (``Client.nthreads``, one cheap call) every ``every`` seconds and at the end: one that
    has left is said through ``on_warning``; one that joins (a restarted one) is watched too. (The scheduler's event
    topic "all" is not used: its replication event cannot be serialised to a subscriber, distributed 2026.11.)"""

    def __init__(self, client, on_warning: Callable[[str], None] | None, every: float = 1.0) -> None:
        self.client, self.on_warning, self.every = client, on_warning, every
        self.known = set(client.nthreads())
        self.lost: list[str] = []
        self.last = time.perf_counter()

    def look(self, force: bool = False) -> None:
        if not force and time.perf_counter() - self.last < self.every:
            return
        self.last = time.perf_counter()
        now = set(self.client.nthreads())
        for address in sorted(self.known - now):
            self.lost.append(address)
            if self.on_warning is not None:
                self.on_warning(WORKER_LOST.format(address=address))
        self.known = now


def _distributed(job: RobustJob, spans: list[tuple[int, int]], workers: int | None, scheduler: str | None,
                 take: Callable[[list[RobustSample]], None],
                 on_warning: Callable[[str], None] | None = None) -> dict:
    """Run the batches on a local cluster (``workers``) or an existing scheduler; hand them to ``take`` in order;
    a worker lost meanwhile is said through ``on_warning`` (Dask re-runs its tasks)."""
    from distributed import Client, LocalCluster, as_completed

    t0 = time.perf_counter()
    cluster = None
    try:
        if workers is not None:
            cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1, host="127.0.0.1",
                                   dashboard_address=None)
            client = Client(cluster)
            where = "local-cluster"
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise InputError(f"scheduler {scheduler!r}: cannot connect ({exc})") from None
            where = scheduler
        try:
            watch = _WorkerWatch(client, on_warning)
            startup = time.perf_counter() - t0
            t1 = time.perf_counter()
            job_f = client.scatter(job, broadcast=True)
            client.run(_warm, job)  # imports and per-structure caches on every worker, before the clock of the tasks
            warm = time.perf_counter() - t1
            t1 = time.perf_counter()
            futures = [client.submit(run_batch, job_f, a, b, pure=False) for a, b in spans]
            order = {f.key: k for k, f in enumerate(futures)}
            ready: dict[int, list] = {}
            nxt = 0
            for fut in as_completed(futures):
                watch.look()
                ready[order[fut.key]] = fut.result()
                fut.release()
                while nxt in ready:
                    take(ready.pop(nxt))
                    nxt += 1
            compute = time.perf_counter() - t1
            watch.look(force=True)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
    return {"scheduler": where, "startup_s": startup, "warmup_s": warm, "compute_s": compute,
            "workers_lost": len(watch.lost)}


def _warm(job: RobustJob) -> None:
    """One sample's analysis on a worker (its result is discarded): the imports and caches a batch would build."""
    _sample(job, 0)

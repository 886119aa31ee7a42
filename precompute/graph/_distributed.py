"""The cost stage of ``vsprite build`` on a Dask cluster (``dask.distributed``).

The candidate chunks of :func:`vsprite.precompute.costs.fast_transition_topk` (both
passes for a range of sprites, against all sprites) are independent and their
result does not depend on how the rows are chunked, so the cluster computes the
same candidates, and the build writes the same bundle, as in-process. The shared
problem (tiles, lower-bound rows: ``N (P + 4 (d + 1))`` bytes) goes to every
worker once (``Client.scatter(broadcast=True)``); each task returns ``(rows, k)``
candidates. Dask does the scheduling; nothing here is a scheduler.

Dask is optional (``pip install 'video-sprites[distributed]'``): this module
imports it only when a cluster is asked for.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

from vsprite.errors import VspriteError

#: Tasks per worker thread: enough to balance load, few enough that the fixed
#: cost per task (~10 ms of scheduling) stays negligible.
TASKS_PER_THREAD = 4
#: Fewest sprites per task.
MIN_TASK_ROWS = 128


def _client_class():
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise VspriteError("--scheduler and --workers need Dask: pip install "
                           "'video-sprites[distributed]'") from None
    return Client, LocalCluster


def dask_chunk_mapper(client):
    """A ``map_chunks`` for :func:`vsprite.precompute.costs.fast_transition_topk` on ``client``."""
    from vsprite.precompute.costs import candidate_chunk

    def map_chunks(problem):
        threads = max(1, sum(client.nthreads().values()))
        n = problem.features.n
        rows = max(MIN_TASK_ROWS, math.ceil(n / (TASKS_PER_THREAD * threads)))
        chunks = problem.chunks(rows)
        shared = client.scatter(problem, broadcast=True)
        futures = client.map(candidate_chunk, [shared] * len(chunks), chunks, pure=False)
        try:
            return client.gather(futures)
        finally:
            client.cancel(futures + [shared])

    return map_chunks


@contextmanager
def cluster(scheduler: str | None = None, workers: int | None = None,
            connect_timeout: float = 10.0):
    """A ``map_chunks`` for the build, or None for in-process (no Dask import).

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler (``tcp://HOST:PORT``).
    workers : int, optional
        Start a ``LocalCluster`` of this many worker processes (one thread each).
    """
    if scheduler is None and not workers:
        yield None
        return
    if scheduler is not None and workers:
        raise VspriteError("give --scheduler or --workers, not both")
    Client, LocalCluster = _client_class()
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise VspriteError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        with client:
            yield dask_chunk_mapper(client)
        return
    with LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                      dashboard_address=None) as local, Client(local) as client:
        yield dask_chunk_mapper(client)

"""The Dask cluster behind ``--backend dask`` (``idmts calibrate``, ``idmts sumo-sweep``)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A ``distributed.Client`` for the duration of a block.

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler; None starts a ``LocalCluster`` of ``workers``
        single-threaded worker processes on 127.0.0.1 (no dashboard), closed at the end.
    workers : int
        Worker processes of the local cluster (at least 1).

    Yields
    ------
    distributed.Client
        The client; closed when the block ends.

    Raises
    ------
    ValueError
        If ``distributed`` is not installed or the scheduler cannot be reached.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValueError("--backend dask needs the 'distributed' package "
                         "(pip install idmts-env[dask])") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=20)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    else:
        cluster = LocalCluster(n_workers=max(int(workers), 1), threads_per_worker=1,
                               processes=True, host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


__all__ = ["dask_client"]

"""The Dask cluster behind ``--backend dask`` (``idmts calibrate``, ``idmts sumo-sweep``)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int, timeout: float = 20.0) -> Iterator[Any]:
    """A ``distributed.Client`` for the duration of a block.

    Parameters
    ----------
    scheduler : str or None
        Address of a running scheduler; None starts a ``LocalCluster`` of ``workers``
        single-threaded worker processes on 127.0.0.1 (no dashboard), closed at the end.
    workers : int
        Worker processes of the local cluster (at least 1).
    timeout : float, default 20
        Seconds to wait for the scheduler (s).

    Yields
    ------
    distributed.Client
        The client; closed when the block ends.

    Raises
    ------
    ValueError
        If ``distributed`` is not installed, or the scheduler cannot be reached or is not a
        Dask scheduler (one line naming the address).
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValueError("--backend dask needs the 'distributed' package "
                         "(from the clone: pip install -e '.[dask]')") from None
    cluster = None
    if scheduler:
        try:
            client = Client(scheduler, timeout=timeout)
        except Exception as exc:  # noqa: BLE001 - unreachable, refused, or another protocol
            # (a non-Dask server's bytes read as a message length: a MemoryError)
            why = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            raise ValueError(f"--scheduler {scheduler}: no Dask scheduler there ({why})"
                             ) from None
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

"""Work spread over Dask (the sweeps of Sec. 5.4.3): a local cluster of worker processes
(``workers=N``) or an existing scheduler (``cluster=ADDRESS``). One unit of work is one call of
a function on one item (a sweep's configuration); the results come back in the main process
as they finish. Each unit seeds its own draws from what it is given, so the numbers do not
depend on how the work is split."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from hrcopt.errors import HrcoptError

__all__ = ["ClusterError", "connect", "dask_map"]


class ClusterError(HrcoptError):
    """The Dask scheduler cannot be reached or the cluster cannot be started."""


def connect(cluster: str, timeout: float):  # noqa: ANN201 - a distributed.Client
    """A client of the Dask scheduler at ``cluster`` (ClusterError, naming it, if it cannot be reached)."""
    from distributed import Client

    try:
        return Client(cluster, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"cannot reach the Dask scheduler at {cluster!r}: {exc}".replace("\n", " ")) from None
    except Exception as exc:  # distributed raises various types for bad addresses
        raise ClusterError(f"cannot reach the Dask scheduler at {cluster!r}: {type(exc).__name__}: {exc}".replace("\n", " ")) from None


def dask_map(function: Callable[..., Any], items: Sequence[Any], arguments: tuple, workers: int | None, cluster: str | None,
             timeout: float, done: Callable[[Any, Any], None]) -> None:
    """``function(item, *arguments)`` for every item on Dask: a local cluster of ``workers``
    processes (one thread each) when ``cluster`` is None, else the scheduler at ``cluster``;
    ``done(item, result)`` is called in this process as each one finishes."""
    from distributed import Client, LocalCluster, as_completed

    local = None
    if cluster is None:
        try:
            local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        except Exception as exc:  # pragma: no cover - environment dependent
            raise ClusterError(f"cannot start a local Dask cluster with {workers} workers: {exc}") from None
        client = Client(local, set_as_default=False)
    else:
        client = connect(cluster, timeout)
    try:
        with client.as_current():
            futures = {client.submit(function, item, *arguments, pure=False): item for item in items}
            for future in as_completed(list(futures)):
                done(futures[future], future.result())
    finally:
        client.close()
        if local is not None:
            local.close()

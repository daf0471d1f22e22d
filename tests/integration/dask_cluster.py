"""A Dask cluster on loopback for the cluster tests, with the annotations distributed lacks."""

from __future__ import annotations

from typing import Any

from distributed import Client, LocalCluster


def loopback_cluster(n_workers: int) -> LocalCluster:
    """``n_workers`` spawned worker processes (one thread each) and a scheduler, every port on
    127.0.0.1, no dashboard: what ``dask scheduler`` + ``dask worker`` give on other machines."""
    return LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=n_workers,
        processes=True,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    )


def connect(target: LocalCluster | str) -> Client:
    """A client of ``target`` (a cluster or a scheduler address), not the process default."""
    return Client(target, set_as_default=False)  # type: ignore[no-untyped-call]


def on_scheduler(client: Client, fn: Any, **kwargs: Any) -> Any:
    """``fn(dask_scheduler=..., **kwargs)`` run inside the scheduler."""
    return client.run_on_scheduler(fn, **kwargs)  # type: ignore[no-untyped-call]

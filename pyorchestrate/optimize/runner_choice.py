"""Which runner a scenario's [algorithm] settings ask for: in-process, a worker pool, or a Dask cluster."""

from __future__ import annotations

from typing import Any

from pyorchestrate.optimize.dask_runner import DaskRunner
from pyorchestrate.optimize.runners import PoolRunner, Runner, SerialRunner


def make_runner(
    task: Any,
    workers: int,
    timeout: float | None = None,
    recycle_after: int = 0,
    dask_address: str | None = None,
) -> Runner:
    """workers = 0: in-process SerialRunner; >= 1: PoolRunner; dask_address ("local" = LocalCluster)."""
    if dask_address:
        address = None if dask_address == "local" else dask_address
        return DaskRunner(task, address, max(1, workers), timeout, recycle_after)
    if workers == 0:
        return SerialRunner(task, recycle_after)
    return PoolRunner(task, workers, timeout, recycle_after)

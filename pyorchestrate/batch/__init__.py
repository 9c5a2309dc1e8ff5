"""Batches: many parameter sets over one system (a unit swapped or not), on worker processes or Dask.

    from pyorchestrate.batch import run_batch
    results = run_batch("systems/amputee_right.ssd", [{"sach.stiffness": k} for k in (300, 600, 900)],
                        stop=16.0, replace={"sach": "fmus/LinearSpring.fmu"}, out="results/stiffness")

Every run goes through the optimiser's runners (`pyorchestrate.optimize.runners`), so a run that hangs
is timed out and one that crashes its process is reported, never taking the batch down with it.
"""

from pyorchestrate import resources  # noqa: F401  shipped system names and the FMU folder, for the core
from pyorchestrate.batch.jobs import RunJob, RunTask
from pyorchestrate.batch.run import STATUSES, BatchResult, run_batch
from pyorchestrate.batch.sets import read_sets

__all__ = ["STATUSES", "BatchResult", "RunJob", "RunTask", "read_sets", "run_batch"]

"""`run_batch`: many parameter sets over one system on the optimiser's runners (worker pool or Dask), each
result in input order with its status; with `out`, one run folder per set and batch.csv."""

from __future__ import annotations

import contextlib
import csv
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyorchestrate import outdir
from pyorchestrate.batch.jobs import RunJob, RunTask
from pyorchestrate.batch.sets import check_names
from pyorchestrate.errors import UserError

#: a run's status in a batch: it ran (its gait verdict says how well), or why it has no result
STATUSES = ("ok", "failed", "timed out", "crashed")
#: the runners' evaluation statuses -> a batch run's
_FROM_RUNNER = {"ok": "ok", "error": "failed", "nonfinite": "failed", "timeout": "timed out",
                "crash": "crashed", "lost": "crashed"}  # fmt: skip
#: summary values batch.csv shows after the status and gait verdict (with the `run` command's metrics)
_HEAD_KEYS = ["gait_verdict", "gait_failures", "end_time", "fell", "fall_reason"]


@dataclass
class BatchResult:
    """One parameter set's run: `status` (STATUSES) and `reason` when it is not ok; `summary` is the run
    summary of pyorchestrate.running (strides, gait_verdict, gait_failures, residual channels, ...),
    empty when the run never ended (crashed, timed out, a value the system refused); `run_dir` with out."""

    index: int
    parameters: dict[str, float]
    status: str
    reason: str = ""
    summary: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0
    run_dir: Path | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def __repr__(self) -> str:
        """One line: the set, its status (and why when not ok), the verdict and the folder; the summary's
        hundred-odd keys are in `.summary`, not in the repr."""
        verdict = self.summary.get("gait_verdict")
        parts = [f"index={self.index}", f"status={self.status!r}"]
        parts += [f"reason={self.reason!r}"] if self.reason else []
        parts += [f"gait_verdict={verdict!r}"] if verdict else []
        parts += [f"seconds={self.seconds:.1f}"]
        parts += [f"run_dir={str(self.run_dir)!r}"] if self.run_dir else []
        return f"BatchResult({', '.join(parts)}, parameters={self.parameters!r})"


Progress = Callable[[int, int, BatchResult], None]


class _Recorded:
    """What write_run_dir needs of a run that ended in a worker: its summary and result.csv's text."""

    def __init__(self, summary: dict[str, Any], csv_text: str) -> None:
        self.summary = summary
        self.csv_text = csv_text

    def to_csv(self, path: Path) -> None:
        with open(path, "w", newline="", encoding="utf-8") as fh:  # byte for byte as `run` writes it
            fh.write(self.csv_text)


def _batch_result(index: int, parameters: dict[str, float], ev: Any) -> BatchResult:
    status = _FROM_RUNNER.get(ev.status, "failed")
    summary = dict(ev.info.get("summary") or {})
    reason = str(ev.info.get("error") or "")
    reason = reason.removeprefix("UserError: ")
    if status == "ok" and summary.get("status") == "failed":
        status, reason = "failed", str(summary.get("error") or "simulation failed")
    return BatchResult(index, parameters, status, reason, summary, ev.seconds)


def _as_sets(parameter_sets: Iterable[Mapping[str, Any]]) -> list[dict[str, float]]:
    sets = []
    for i, s in enumerate(parameter_sets):
        values = {}
        for name, value in dict(s).items():
            try:
                values[str(name)] = float(value)
            except (TypeError, ValueError):
                raise UserError(f"parameter set {i}: {name}: expected a number, got {value!r}") from None
        sets.append(values)
    return sets


def _make_runner(
    runner: Any,
    task: RunTask,
    workers: int,
    timeout: float | None,
    dask_address: str | None,
    allow_in_process: bool,
) -> tuple[Any, bool]:
    """(runner bound to the batch's task, whether run_batch owns it and closes it)."""
    from pyorchestrate.optimize.dask_runner import DaskRunner
    from pyorchestrate.optimize.runners import PoolRunner, Runner

    if isinstance(runner, Runner):
        runner.bind(task)
        return runner, False
    if not isinstance(workers, int) or workers < 1:
        raise UserError(f"workers: expected an integer >= 1, got {workers!r}")
    if runner in (None, "pool"):
        return PoolRunner(task, workers=workers, timeout=timeout), True
    if runner == "dask":
        address = None if dask_address in (None, "local") else dask_address
        return DaskRunner(task, address, workers, timeout, allow_in_process=allow_in_process), True
    raise UserError(f"runner: expected None, 'pool', 'dask' or a Runner object, got {runner!r}")


def run_batch(
    system: str | Path,
    parameter_sets: Iterable[Mapping[str, float]],
    *,
    stop: float,
    step: float = 1e-3,
    replace: Mapping[str, str | Path] | None = None,
    runner: Any = None,
    workers: int = 2,
    timeout: float | None = 600.0,
    out: str | Path | None = None,
    dask_address: str | None = None,
    allow_in_process: bool = False,
    figures: bool = False,
    metrics: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
    force: bool = False,
) -> list[BatchResult]:
    """Run `system` (an .ssd, an .ssp or a shipped name; `replace` swaps units' FMUs) once per parameter
    set ({unit.parameter: value} on top of the system's own values) for `stop` s at `step` s.

    runner: None or "pool" (`workers` processes), "dask" (a LocalCluster of `workers`, or the scheduler at
    `dask_address`; daemonic dask workers are refused unless `allow_in_process`), or a Runner object of
    pyorchestrate.optimize.runners (its own settings; the caller closes it). A run past `timeout` s is
    killed ("timed out"), one whose process dies is "crashed", one that fails is "failed": the batch goes
    on. Results come back in the order of the sets; `progress(done, total, result)` as each run ends.
    With `out`, a new or empty folder, each run is written to out/run_NNN (result.csv, summary.json and,
    with `figures`, the figures) and out/batch.csv gets one row per set. Names the system does not have
    stop the batch before it starts (UserError). With `force` a non-empty `out` is moved aside
    (outdir.move_aside) once `out` is locked and the sets are accepted."""
    from pyorchestrate.cosim.execution import step_count
    from pyorchestrate.cosim.system import System

    sets = _as_sets(parameter_sets)
    sys_obj = System.load(system)
    for unit, path in (replace or {}).items():
        sys_obj.replace(unit, path)
    check_names(sys_obj, sets)
    step_count(sys_obj.start_time, stop, step)  # a one-line UserError for a bad stop/step
    pairs = tuple((unit, str(Path(sys_obj.components[unit].path).resolve())) for unit in (replace or {}))
    if not sets:
        return []
    claim = outdir.claim(out, force=force, what="out") if out is not None else None
    the_runner, own = None, False
    try:
        if claim is not None:
            claim.make_way()  # only now: out is ours and the input was accepted
            check_out(out)
        the_runner, own = _make_runner(runner, RunTask(), workers, timeout, dask_address, allow_in_process)
        where = str(sys_obj.path)
        if the_runner.remote:  # its workers may be on other machines: the system travels with the task
            from pyorchestrate.batch.jobs import SHIPPED
            from pyorchestrate.cosim.shipping import archive_bytes

            where, pairs = SHIPPED, ()  # the archive holds the swapped units too
            the_runner.bind(RunTask(archive_bytes(sys_obj)))
    except BaseException:
        if own and the_runner is not None:
            the_runner.close()
        if claim is not None:
            claim.release()
        raise
    jobs = [RunJob(where, s, float(stop), float(step), pairs, out is not None, dict(metrics or {}))
            for s in sets]  # fmt: skip
    created = out is not None and not Path(out).exists()
    results: list[BatchResult | None] = [None] * len(sets)
    width = max(3, len(str(len(sets))))
    done = 0

    def on_result(i: int, ev: Any) -> None:
        nonlocal done
        r = _batch_result(i, sets[i], ev)
        csv_text = ev.info.pop("csv", None)  # large: written now, not kept
        if out is not None and csv_text is not None:
            r.run_dir = Path(out) / f"run_{i + 1:0{width}d}"
            _write_run(r, csv_text, figures)
        results[i] = r
        done += 1
        if progress is not None:
            progress(done, len(sets), r)

    try:
        if out is not None:
            Path(out).mkdir(parents=True, exist_ok=True)
        the_runner.map(jobs, on_result=on_result)
    finally:
        if own:
            the_runner.close()
        if out is not None and done:  # an interrupted batch says which sets ran
            write_batch_csv(Path(out) / "batch.csv", sets, results)
        elif created:
            with contextlib.suppress(OSError):
                Path(out).rmdir()  # nothing ran (a refused cluster): no empty folder left behind
        if claim is not None:
            claim.release()
    return [r for r in results if r is not None]


def check_out(out: str | Path, what: str = "out") -> None:
    """A one-line UserError unless `out` is a new or empty folder that can be written: a batch never
    writes over earlier results."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise UserError(f"{what} {path}: exists and is not a directory")
    if path.is_dir() and any(path.iterdir()):
        raise UserError(
            f"{what} {path}: already exists and is not empty; choose another directory "
            "(a batch never writes over earlier results)"
        )
    outdir.check_writable(path, what)


def _write_run(r: BatchResult, csv_text: str, figures: bool) -> None:
    from pyorchestrate.report.hooks import run_figure_hook
    from pyorchestrate.rundir import write_run_dir

    extra = {"batch": {"run": r.index + 1, "parameters": r.parameters, "status": r.status}}
    write_run_dir(_Recorded(r.summary, csv_text), r.run_dir, figures=run_figure_hook(figures), extra=extra)


def write_batch_csv(path: Path, sets: list[dict[str, float]], results: list[BatchResult | None]) -> None:
    """One row per set: run, folder, its parameters, status, reason, gait verdict and the `run` command's
    metrics (a set that never ran, the batch having been interrupted, says "not run"; a run that fell shows
    its verdict, failures and fall reason, and no metric)."""
    from pyorchestrate.running.schema import HEADLINE_KEYS, lookup

    names: list[str] = []
    for s in sets:
        names += [n for n in s if n not in names]
    keys = [*_HEAD_KEYS, *HEADLINE_KEYS, "wall_time_s"]
    tmp = outdir.unique_tmp(path)
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "folder", *names, "status", "reason", *keys])
        for i, s in enumerate(sets):
            r = results[i]
            if r is None:
                w.writerow([i + 1, "", *[s.get(n, "") for n in names], "not run", "", *[""] * len(keys)])
                continue
            fell = bool(r.summary.get("fell")) or r.summary.get("status") == "fell"
            # a run that fell: its verdict and why, no measurement of the falling body reads as a result
            cells = [_cell(lookup(r.summary, k)) if not fell or k in _HEAD_KEYS else "" for k in keys]
            folder = r.run_dir.name if r.run_dir is not None else ""
            w.writerow([i + 1, folder, *[s.get(n, "") for n in names], r.status, r.reason, *cells])
    tmp.replace(path)


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, list):
        return "; ".join(str(v) for v in value)
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    return value

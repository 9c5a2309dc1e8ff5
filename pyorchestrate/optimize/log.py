"""The optimisation's log: log.csv (one row per generation or iteration), evaluations.jsonl (every
evaluation) and the per-generation line on the terminal."""

from __future__ import annotations

import csv
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from pyorchestrate import outdir, progress
from pyorchestrate.optimize.problem import OptimizationProblem
from pyorchestrate.optimize.runners import EvalResult

LOG_FIELDS = [
    "stage",
    "iteration",
    "n_eval",
    "n_fresh",
    "n_cached",
    "n_failed",
    "batch",
    "best",
    "stage_best",
    "mean",
    "evals_per_s",
    "wall_s",
    "elapsed_s",
]

Echo = Callable[[str], None] | None


class RunLog:
    """Writes log.csv / evaluations.jsonl and prints the per-generation line (through tqdm when a bar shows)."""

    def __init__(self, out: Path, echo: Echo, history: list[dict[str, Any]]) -> None:
        self.out = out
        self.echo = echo
        self.history = history
        self.bar: tqdm | None = None
        self.stage = ""
        self.iteration = 0
        path = out / "evaluations.jsonl"
        # a resumed run drops what the interrupted generation wrote after the last checkpoint
        offset = history[-1].get("_evals_offset") if history else None
        size = path.stat().st_size if path.exists() else 0
        if offset is not None and size > offset:
            with open(path, "r+b") as fh:
                fh.truncate(offset)
        elif offset is not None and size < offset:  # shortened or replaced since the checkpoint
            outdir.warn(
                f"{path}: holds {size} of the {offset} bytes the checkpoint recorded: the log of the "
                "earlier evaluations is incomplete (the optimisation itself resumes from the checkpoint)"
            )
        self._evals = open(path, "a", encoding="utf-8")  # noqa: SIM115
        self.muted = False
        self.first_error: str | None = None
        #: every objective of an evaluation (a multi-objective problem's `objective_vector`), else None
        self.objectives: Callable[[EvalResult], list[float]] | None = None

    def on_evaluated(self, X: np.ndarray, results: list[EvalResult], values: list[float]) -> None:
        if self.muted:
            return
        for x, r, v in zip(X, results, values, strict=True):
            if not r.ok and self.first_error is None:
                self.first_error = f"{r.status}: {r.info.get('error', 'objective not finite')}"
            rec = {
                "stage": self.stage,
                "iteration": self.iteration,
                "x": [float(t) for t in x],
                "f": v,
                "raw_f": None if math.isnan(r.f) else r.f,
                "status": r.status,
                "cached": r.cached,
                "seconds": round(r.seconds, 6),
                "info": r.info,
            }
            if self.objectives is not None:
                rec["objectives"] = self.objectives(r)
            self._evals.write(json.dumps(rec, allow_nan=True) + "\n")
            progress.detail(
                f"  {self.stage} {self.iteration}: x [{', '.join(f'{t:.6g}' for t in x)}]  f {v:.6g}  "
                f"{r.status}{' (cached)' if r.cached else ''}  {r.seconds:.2f} s"
            )
        self._evals.flush()

    def offset(self) -> int:
        """Bytes of evaluations.jsonl written so far (stored with each checkpointed row)."""
        self._evals.flush()
        return self._evals.tell()

    def row(self, row: dict[str, Any], show: bool = True) -> None:
        self.history.append(row)
        self.write_csv()
        if show and self.echo is not None:
            line = (
                f"{row['stage']:>7} {row['iteration']:4d}  best {row['best']:.6g}  mean {row['mean']:.6g}  "
                f"failed {row['n_failed']}  evals {row['n_eval']} ({row['n_cached']} cached)  "
                f"{row['evals_per_s']:.2f} evals/s"
                + (f"  Pareto front {row['front']}" if row.get("front") is not None else "")
            )
            if self.bar is not None and not self.bar.disable:
                self.bar.write(line, file=sys.stderr)
            else:
                self.echo(line)

    def write_csv(self) -> None:
        tmp = outdir.unique_tmp(self.out / "log.csv")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=LOG_FIELDS)
            w.writeheader()
            for r in self.history:
                w.writerow({k: r.get(k) for k in LOG_FIELDS})
        tmp.replace(self.out / "log.csv")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self._evals.close()


def log_row(
    stage: str,
    iteration: int,
    problem: OptimizationProblem,
    before: dict[str, int],
    wall: float,
    pop_F: np.ndarray,
    stage_best: float,
    t_start: float,
) -> dict[str, Any]:
    c = problem.counts
    good = pop_F[np.isfinite(pop_F) & (pop_F < problem.penalty)]
    fresh = c["fresh"] - before["fresh"]
    return {
        "stage": stage,
        "iteration": iteration,
        "n_eval": c["evaluations"],
        "n_fresh": c["fresh"],
        "n_cached": c["cached"],
        "n_failed": c["failed"],
        "batch": c["evaluations"] - before["evaluations"],
        "best": float(problem.best["f"]) if problem.best else math.nan,
        "stage_best": float(stage_best),
        "mean": float(good.mean()) if good.size else math.nan,
        "evals_per_s": fresh / wall if wall > 0 else 0.0,
        "wall_s": round(wall, 6),
        "elapsed_s": round(time.perf_counter() - t_start, 3),
    }

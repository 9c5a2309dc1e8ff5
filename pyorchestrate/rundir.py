"""The run directory: result.csv, summary.json and the figures of one run, written by every command that
runs a system (`run`, `batch`, `sweep`, `demo`, `reproduce`). It is written in a temporary folder next to
the target and renamed into place, so the target is either the old complete result or the new one; an
interrupted run (SIGINT/SIGTERM, also while figures are drawn) publishes nothing. The figures are drawn
by a function the caller passes in (e.g. pyorchestrate.report.figures.run_figures): this writer sits
below the running layer and knows no figure."""

from __future__ import annotations

import datetime
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from pyorchestrate import outdir, progress
from pyorchestrate.plain import plain
from pyorchestrate.provenance import versions


def finite(x):
    """JSON-safe copy: non-finite floats become None (JSON has no NaN)."""
    return plain(x)


#: draws a run's figures into its (temporary) run folder, which holds result.csv and summary.json
FigureHook = Callable[[Path], object]


def write_run_dir(result, out: Path, *, figures: FigureHook | None = None, extra: dict | None = None) -> dict:
    """result.csv, summary.json and (when `figures` is given) the figures it draws into `out`, written in
    a temporary folder next to it and moved into place (an existing `out` is replaced only after the new
    one is complete). Returns the summary as written."""
    out = Path(out)
    out.resolve().parent.mkdir(parents=True, exist_ok=True)
    tmp = outdir.publish_tempdir(out)  # .NAME.tmp-PID-*: removed on exit, swept when its process is gone
    try:
        result.to_csv(tmp / "result.csv")
        summary = dict(result.summary)
        summary.update(extra or {})
        summary["created"] = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        summary["versions"] = versions()
        summary["figures"] = None

        def write_summary() -> None:
            with open(tmp / "summary.json", "w") as fh:
                json.dump(finite(summary), fh, indent=2)
                fh.write("\n")

        write_summary()  # the figures hook sees result.csv and summary.json
        if figures is not None:
            progress.stage(f"drawing the figures of {out.name}")  # the heartbeat says so
            try:
                figures(tmp)
                figs = [p for p in tmp.rglob("*") if p.suffix in (".png", ".svg", ".gif", ".html")]
                summary["figures"] = sorted(str(p.relative_to(tmp)) for p in figs)
            except Exception as exc:  # figures never cost the run its results
                outdir.raise_if_interrupted()  # ... but an interrupted run is not published
                summary["figures"] = f"failed: {type(exc).__name__}: {exc}"
                print(f"warning: figures failed: {exc}", file=sys.stderr)
            write_summary()
        outdir.raise_if_interrupted()
        outdir.apply_umask(tmp)  # mkdtemp makes 0700; a result gets the mode a plain mkdir would
        _move_into_place(tmp, out)
    except BaseException:
        outdir.remove_tempdir(tmp)
        raise
    return summary


def _move_into_place(tmp: Path, out: Path) -> None:
    """Rename tmp to out; an existing out is first renamed aside and removed only after the swap."""
    if not out.exists():
        os.replace(tmp, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.resolve().parent))
    os.rmdir(old)
    os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        os.replace(old, out)  # put the previous result back
        raise
    shutil.rmtree(old, ignore_errors=True)

"""Batches: parameter sets over a system with a swapped unit on the worker pool, results in order, a
failing set reported without stopping the batch, run folders and batch.csv that never overwrite, daemonic
Dask workers refused (not silently run unprotected), and one-line errors for a bad CSV of sets."""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import pytest

from pyorchestrate.batch import read_sets, run_batch
from pyorchestrate.cli import main
from pyorchestrate.cosim.system import System
from pyorchestrate.errors import UserError
from pyorchestrate.optimize.runners import PoolRunner

ROOT = Path(__file__).resolve().parent.parent
SYSTEM = ROOT / "systems" / "amputee_right.ssd"
LINEAR = ROOT / "fmus" / "LinearSpring.fmu"
REPLACE = {"sach": str(LINEAR)}
STOP = 0.5


def test_three_sets_over_a_swapped_unit_come_back_in_order_and_distinct() -> None:
    stiffness = [900.0, 300.0, 600.0]
    seen: list[tuple[int, int]] = []
    results = run_batch(
        SYSTEM,
        [{"sach.stiffness": k} for k in stiffness],
        stop=STOP,
        replace=REPLACE,
        workers=2,
        progress=lambda done, total, r: seen.append((done, total)),
    )
    assert [r.index for r in results] == [0, 1, 2]
    assert [r.status for r in results] == ["ok"] * 3
    # each result is its own set's run: the summary names the value the run used
    assert [r.summary["parameters"]["sach.stiffness"] for r in results] == stiffness
    assert all(r.summary["end_time"] == pytest.approx(STOP) for r in results)
    assert all(r.summary["gait_verdict"] in ("passed", "failed") for r in results)
    assert len({r.summary["ankle_rms_deg"] for r in results}) == 3  # a stiffer foot moves the ankle less
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_a_set_the_system_refuses_fails_alone_and_the_batch_goes_on() -> None:
    sets = [{"sach.stiffness": 500.0}, {"sach.stiffness": math.nan}, {"sach.stiffness": 700.0}]
    results = run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, workers=1)
    assert [r.status for r in results] == ["ok", "failed", "ok"]
    assert "'sach.stiffness' = nan, expected a finite number" in results[1].reason
    assert results[1].summary == {}
    assert results[2].summary["parameters"]["sach.stiffness"] == 700.0


def test_a_run_past_the_timeout_is_killed_and_reported() -> None:
    results = run_batch(
        SYSTEM, [{"sach.stiffness": 500.0}], stop=20.0, replace=REPLACE, workers=1, timeout=0.3
    )
    assert results[0].status == "timed out"
    assert "exceeded 0.3 s" in results[0].reason


def test_a_runner_object_is_used_with_its_settings_and_keeps_its_workers() -> None:
    with PoolRunner(None, workers=1, timeout=60) as pool:
        first = run_batch(SYSTEM, [{"sach.stiffness": 300.0}], stop=STOP, replace=REPLACE, runner=pool)
        second = run_batch(SYSTEM, [{"sach.stiffness": 800.0}], stop=STOP, replace=REPLACE, runner=pool)
        assert pool.stats["workers_started"] == 1  # the second batch reused the first one's worker
    assert [r.summary["parameters"]["sach.stiffness"] for r in first + second] == [300.0, 800.0]


def test_out_writes_run_folders_and_batch_csv_and_refuses_a_non_empty_folder(tmp_path: Path) -> None:
    out = tmp_path / "batch"
    sets = [{"sach.stiffness": 400.0}, {"sach.stiffness": -5.0}]  # LinearSpring: stiffness >= 0
    results = run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, workers=2, out=out)
    assert results[0].run_dir == out / "run_001" and results[1].run_dir is None
    assert (out / "run_001" / "result.csv").stat().st_size > 0
    written = (out / "run_001" / "summary.json").read_bytes()
    assert b'"sach.stiffness": 400.0' in written
    with open(out / "batch.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["run"], r["folder"], r["sach.stiffness"], r["status"]) for r in rows] == [
        ("1", "run_001", "400.0", "ok"),
        ("2", "", "-5.0", "failed"),
    ]
    assert "below its minimum" in rows[1]["reason"]
    assert rows[0]["gait_verdict"] == results[0].summary["gait_verdict"]
    with pytest.raises(UserError, match="not empty"):
        run_batch(SYSTEM, sets[:1], stop=STOP, replace=REPLACE, out=out)
    assert (out / "run_001" / "summary.json").read_bytes() == written  # nothing overwritten
    assert sorted(p.name for p in out.iterdir()) == ["batch.csv", "run_001"]


def test_daemonic_dask_workers_are_refused_unless_in_process_is_allowed(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    # a plain LocalCluster: its worker processes are daemonic and cannot start the protecting process
    with LocalCluster(
        n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=logging.CRITICAL
    ) as cluster:
        sets = [{"sach.stiffness": 500.0}]
        with pytest.raises(UserError, match=r"daemonic.*distributed\.worker\.daemon': False"):
            run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, runner="dask",
                      dask_address=cluster.scheduler_address, out=tmp_path / "refused")  # fmt: skip
        assert not (tmp_path / "refused").exists()
        results = run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, runner="dask",
                            dask_address=cluster.scheduler_address, allow_in_process=True)  # fmt: skip
    assert [r.status for r in results] == ["ok"]
    assert results[0].summary["parameters"]["sach.stiffness"] == 500.0
    # the LocalCluster the batch starts itself has non-daemonic workers: protected runs, in order
    sets = [{"sach.stiffness": 500.0}, {"sach.stiffness": math.nan}, {"sach.stiffness": 600.0}]
    results = run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, runner="dask", workers=1)
    assert [(r.status, r.summary.get("parameters", {}).get("sach.stiffness")) for r in results] == [
        ("ok", 500.0),
        ("failed", None),
        ("ok", 600.0),
    ]


def test_a_name_the_system_lacks_stops_the_batch_before_it_starts(tmp_path: Path) -> None:
    sets = [{"sach.stiffness": 500.0}, {"sach.stiffnes": 600.0}]
    with pytest.raises(
        UserError, match=r"^parameter set 1: sach.stiffnes: unit 'sach' \(LinearSpring.fmu\) has no"
    ):
        run_batch(SYSTEM, sets, stop=STOP, replace=REPLACE, out=tmp_path / "b")
    assert not (tmp_path / "b").exists()


@pytest.fixture(scope="module")
def linear_system() -> System:
    system = System.load(SYSTEM)
    system.replace("sach", LINEAR)
    return system


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("sach.stiffness,sach.stifness\n1,2\n", "row 1, column 2 'sach.stifness': unit 'sach' (LinearSpring.fmu) has no variable 'stifness'"),
        ("sach.stiffness,sach.thetaRest\n300,0\n\n400,abc\n", "row 4, column 2 'sach.thetaRest': expected a finite number, got 'abc'"),
        ("sach.stiffness\n300\n400,1\n", "row 3: 2 cells, the header has 1 columns"),
        ("sach.stiffness\n", "only a header row; expected one row per parameter set"),
        ("foot.k\n1\n", "row 1, column 1 'foot.k': the system has no unit 'foot' (units: body, controller, residual, sach, lock, ankle_sum)"),
    ],
)  # fmt: skip
def test_bad_sets_csv_is_one_line_naming_file_row_and_column(
    tmp_path: Path, linear_system: System, text: str, message: str
) -> None:
    path = tmp_path / "sets.csv"
    path.write_text(text)
    with pytest.raises(UserError) as exc:
        read_sets(path, linear_system)
    assert str(exc.value) == f"{path}: {message}"


def test_cli_batch_writes_the_sets_and_a_bad_csv_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sets = tmp_path / "sets.csv"
    sets.write_text("sach.stiffness\n300\n800\n")
    args = ["batch", str(SYSTEM), "--sets", str(sets), "--stop", str(STOP), "--replace", f"sach={LINEAR}"]
    assert main([*args, "--out", str(tmp_path / "b"), "--workers", "1", "--quiet"]) == 0
    with open(tmp_path / "b" / "batch.csv", newline="") as fh:
        assert [r["sach.stiffness"] for r in csv.DictReader(fh)] == ["300.0", "800.0"]
    sets.write_text("sach.stiffness\nabc\n")
    capsys.readouterr()
    assert main([*args, "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {sets}: row 2, column 1 'sach.stiffness': expected a finite number, got 'abc'\n"
    assert not (tmp_path / "c").exists()


def test_batch_result_repr_is_one_short_line() -> None:
    from pyorchestrate.batch.run import BatchResult

    summary = {f"metric_{i}": float(i) for i in range(150)} | {"gait_verdict": "running"}
    r = BatchResult(
        index=3, parameters={"sach.a": 1.0}, status="failed", reason="fell at 2.1 s", summary=summary
    )
    text = repr(r)
    assert "\n" not in text and len(text) < 200 and "metric_" not in text
    assert "status='failed'" in text and "fell at 2.1 s" in text and "sach.a" in text


def test_batch_csv_shows_a_fallen_run_as_failed_without_its_numbers(tmp_path: Path) -> None:
    from pyorchestrate.batch.run import BatchResult, write_batch_csv

    fell = {"status": "fell", "fell": True, "fall_reason": "HAT angle 5e8 deg", "gait_verdict": "failed",
            "gait_failures": ["fell at 2.25 s"], "end_time": 2.25, "strides": 2, "ankle_rms_deg": 2.0e4}  # fmt: skip
    ok = {"status": "completed", "gait_verdict": "passed", "strides": 21, "ankle_rms_deg": 7.08}
    results = [BatchResult(0, {"sach.a": 0.8}, "ok", "", fell), BatchResult(1, {"sach.a": 1.0}, "ok", "", ok)]
    write_batch_csv(tmp_path / "batch.csv", [{"sach.a": 0.8}, {"sach.a": 1.0}], results)
    with open(tmp_path / "batch.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["gait_verdict"] == "failed" and rows[0]["gait_failures"] == "fell at 2.25 s"
    assert rows[0]["fall_reason"] == "HAT angle 5e8 deg"
    assert rows[0]["ankle_rms_deg"] == "" and rows[0]["strides"] == ""
    assert float(rows[1]["ankle_rms_deg"]) == 7.08

"""The run's fast paths give what the slow ones gave: the vGRF hump count (a small peak finder instead of
importing scipy.signal) and result.csv (one %-format per block instead of csv.writer per value)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from pyorchestrate.cosim.observer import write_csv
from pyorchestrate.running.grf import HUMP_DIP_BW, humps


def _scipy_humps(curve: np.ndarray, dip: float) -> int:
    from scipy.signal import find_peaks

    c = np.r_[0.0, curve, 0.0]
    return int(len(find_peaks(c, height=0.5, prominence=dip)[0]))


@pytest.mark.parametrize("seed", range(5))
def test_humps_count_as_scipy_find_peaks(seed):
    """Smooth stances, noisy ones, flat tops and plateaus: the same count as scipy's find_peaks."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, 101)
    for _ in range(200):
        a, b = rng.uniform(0.3, 3.0, size=2)
        curve = a * np.sin(np.pi * s) + b * np.sin(np.pi * s) ** 8 * np.cos(rng.uniform(0, 9) * s)
        curve = curve + rng.normal(scale=rng.choice([0.0, 0.02, 0.2]), size=s.size)
        if rng.uniform() < 0.3:
            curve = np.round(curve, 1)  # plateaus: a flat top counts once, at its middle
        for dip in (HUMP_DIP_BW, 0.05):
            assert humps(curve, dip) == _scipy_humps(curve, dip)


def test_result_csv_is_the_csv_writer_text(tmp_path):
    """Byte for byte what csv.writer gives with repr(time) and format(value, '.7g') / repr(value),
    including NaN, infinities, -0.0 and an empty table."""
    rng = np.random.default_rng(3)
    t = np.arange(2500) * 2e-3
    data = rng.normal(size=(2500, 7)) * 10.0 ** rng.integers(-9, 9, size=7)
    data[5, :4] = [np.nan, np.inf, -np.inf, -0.0]
    cols = [f"u{i}.y[{i}]" for i in range(7)]
    for digits in (7, None):
        ref = tmp_path / "ref.csv"
        with open(ref, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time", *cols])
            for ti, row in zip(t, data, strict=True):
                cells = [repr(float(x)) if digits is None else format(x, ".7g") for x in row.tolist()]
                w.writerow([repr(float(ti)), *cells])
        write_csv(tmp_path / "new.csv", t, cols, data, digits=digits)
        assert (tmp_path / "new.csv").read_bytes() == ref.read_bytes()
    write_csv(tmp_path / "empty.csv", np.zeros(0), cols, np.zeros((0, 7)))
    assert (tmp_path / "empty.csv").read_text() == "time," + ",".join(cols) + "\n"

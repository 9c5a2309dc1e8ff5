"""Stride detection and folding on synthetic signals with a known period."""

from __future__ import annotations

import numpy as np
import pytest

from pyorchestrate.report.results import fold_intervals, fold_strides
from pyorchestrate.running.contacts import (
    STANCE_THRESHOLD_N,
    complete_stances,
    contact_intervals,
    foot_strikes,
)

T = 0.7  # stride period (s)
DT = 1e-3


def _contact(t: np.ndarray, duty: float = 0.38, offset: float = 0.1) -> np.ndarray:
    """Vertical force (N): 800 N in stance for the first `duty` of each stride, strides starting at
    offset + k T, else 0."""
    phase = ((t - offset) / T) % 1.0
    return 800.0 * ((phase < duty) & (t >= offset)).astype(float)


def test_strikes_and_strides_of_a_periodic_contact():
    """5.0 s with strikes at 0.1 + k·0.7 s: 7 strikes, 6 complete strides, 5 after the first."""
    t = np.arange(0.0, 5.0, DT)
    s = foot_strikes(t, _contact(t))
    assert len(s) == 7
    assert s == pytest.approx(0.1 + T * np.arange(7), abs=1.5 * DT)
    y = np.sin(2 * np.pi * (t - 0.1) / T)
    rows = fold_strides(t, y, s)
    assert rows.shape == (5, 101)
    assert fold_strides(t, y, s, skip_first=False).shape == (6, 101)
    # every stride folds onto one period of the sine: 0 % and 100 % equal, quarter stride = peak
    pct = np.linspace(0, 1, 101)
    assert rows == pytest.approx(np.tile(np.sin(2 * np.pi * pct), (5, 1)), abs=0.01)


def test_a_scuff_and_a_bounce_are_contacts_chatter_and_short_lifts_are_not():
    """A 7 ms toe tap in swing and a 50 ms bounce after foot strike (both seen in the amputee FMU) are
    contacts of their own; a 4 ms touch and a 20 ms lift (shorter than any flight) are not."""
    t = np.arange(0.0, 3.0, DT)
    c = _contact(t)
    c[(t > 0.55) & (t < 0.5545)] = 800.0  # chatter in swing
    c[(t > 0.83) & (t < 0.85)] = 0.0  # a 20 ms lift 30 ms into the second stance (stance 0.8-1.066 s)
    assert foot_strikes(t, c) == pytest.approx([0.1, 0.8, 1.5, 2.2, 2.9], abs=1.5 * DT)
    assert len(contact_intervals(t, c > STANCE_THRESHOLD_N)) == 5
    c[(t > 0.55) & (t < 0.5585)] = 800.0  # a 7 ms scuff in swing (first to last sample)
    c[(t > 0.83) & (t < 0.88)] = 0.0  # a 50 ms bounce
    assert foot_strikes(t, c) == pytest.approx([0.1, 0.55, 0.8, 0.88, 1.5, 2.2, 2.9], abs=1.5 * DT)


def test_run_starting_in_contact_has_no_strike_at_the_first_sample():
    t = np.arange(0.0, 2.0, DT)
    s = foot_strikes(t, _contact(t, offset=0.0))
    assert s[0] == pytest.approx(T, abs=1.5 * DT) and len(s) == 2


def test_fold_of_a_vector_signal_and_too_short_records():
    """(N, m) signals fold to (n, 101, m); a record without two strikes gives no stride (shape kept)."""
    t = np.arange(0.0, 3.0, DT)
    y = np.stack([np.cos(2 * np.pi * t / T), t], axis=-1)
    s = foot_strikes(t, _contact(t))
    assert fold_strides(t, y, s).shape == (3, 101, 2)  # strikes 0.1 ... 2.9 s: 4 strides, first skipped
    assert fold_strides(t, y[:, 0], s[:1]).shape == (0, 101)


def test_stance_intervals_leave_out_cut_stances():
    """Force above 20 N; a stance cut by the record start is left out; each stance folds onto 0-100 %."""
    t = np.arange(0.0, 2.0, DT)
    f = 1500.0 / 800.0 * _contact(t, offset=-0.1) * np.sin(np.pi * ((((t + 0.1) / T) % 1.0) / 0.38)) ** 2
    iv = complete_stances(t, f)
    assert len(iv) == 2  # stances at 0.6 and 1.3 s; the one at -0.1 s is cut by t = 0
    assert [a for a, _ in iv] == pytest.approx([0.6, 1.3], abs=0.02)
    rows = fold_intervals(t, f, iv)
    assert rows.shape == (2, 101)
    assert rows[:, 50] == pytest.approx(1500.0, rel=0.02)

"""Foot contacts, strikes and strides: the one definition every consumer calls.

A foot is in stance while its vertical ground force exceeds `STANCE_THRESHOLD_N` (`in_stance`; the 20 N
of the data processing, in BW of a body `stance_threshold_bw`). A stance is an interval of that
predicate: every touch longer than `MIN_TOUCH_S` counts (a toe scuff in swing is a contact, a trip), and
only a lift shorter than `MERGE_GAP_S`, shorter than the shortest flight phase of running, is merged
into the stance around it (a bounce that leaves the ground longer is a second contact). A foot strike is the start of a stance (not
the first sample: a record that starts in stance has no strike there). A stride of one foot runs
from one of its strikes to the next. A runner has exactly one contact per foot per stride, alternating
right/left; a foot that lands twice in one gait cycle (a stutter) or two strikes of one foot without one
of the other in between are *double contacts*, and they fail the gait.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: vertical ground force (N) above which a foot is in stance (the data's toe-off threshold)
STANCE_THRESHOLD_N = 20.0
#: a touch must last longer than this (s) to count: contact-model chatter, not a foot coming down
MIN_TOUCH_S = 0.005
#: contact intervals closer than this (s) are one stance: shorter than the shortest flight of running
#: (the data's flight time at 2 m/s, 44 ± 15 ms, running_spatiotemporal.csv)
MERGE_GAP_S = 0.03
#: a stride shorter than this fraction of the gait clock's period is a second contact within one cycle
SHORT_STRIDE_FRACTION = 0.75


def in_stance(vgrf_N: np.ndarray, threshold_N: float = STANCE_THRESHOLD_N) -> np.ndarray:
    """The stance predicate: vertical ground force (N) above `threshold_N`, elementwise."""
    return np.asarray(vgrf_N, dtype=float) > threshold_N


def stance_threshold_bw(body_weight_N: float) -> float:
    """STANCE_THRESHOLD_N in body weights of a body of `body_weight_N` (for forces given in BW)."""
    return STANCE_THRESHOLD_N / body_weight_N


def contact_intervals(
    time: np.ndarray, on: np.ndarray, min_touch: float = MIN_TOUCH_S, merge_gap: float = MERGE_GAP_S
) -> list[tuple[float, float]]:
    """(start, end) of the intervals where `on` holds, after dropping touches not longer than `min_touch`
    s and then merging intervals separated by less than `merge_gap` s.

    An interval still open at the last sample ends there (and is kept, however short); one open at the
    first sample starts there.
    """
    time = np.asarray(time, dtype=float)
    on = np.asarray(on, dtype=bool)
    if not on.any():
        return []
    edges = np.diff(np.r_[0, on.astype(np.int8), 0])
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    t_end = float(time[-1])
    iv = [(float(time[a]), float(time[b])) for a, b in zip(starts, ends, strict=True)]
    iv = [(a, b) for a, b in iv if b - a > min_touch + 1e-12 or b >= t_end]
    merged: list[tuple[float, float]] = []
    for a, b in iv:
        if merged and a - merged[-1][1] < merge_gap:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    return merged


def stances(time: np.ndarray, vgrf_N: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) of a foot's stances from its vertical ground force (N)."""
    return contact_intervals(time, in_stance(vgrf_N))


def complete_stances(time: np.ndarray, vgrf_N: np.ndarray) -> list[tuple[float, float]]:
    """The stances not cut by the start or the end of the record."""
    time = np.asarray(time, dtype=float)
    return [(a, b) for a, b in stances(time, vgrf_N) if a > time[0] and b < time[-1]]


def _strikes(time: np.ndarray, intervals: list[tuple[float, float]]) -> np.ndarray:
    return np.asarray([a for a, _ in intervals if a > time[0]])


def foot_strikes(time: np.ndarray, vgrf_N: np.ndarray) -> np.ndarray:
    """Foot-strike times (s) from a foot's vertical ground force (N): the starts of its stances; a run
    that starts in contact has no strike at its start."""
    time = np.asarray(time, dtype=float)
    return _strikes(time, stances(time, vgrf_N))


def per_cycle(strikes: np.ndarray, clock_period: float) -> float | None:
    """Contacts per gait-clock cycle from a foot's strikes: the contacts after the first over the clock
    cycles from the first strike to the last (1 for a runner, whatever the record's length; None without
    a cycle between them)."""
    if len(strikes) < 2 or strikes[-1] - strikes[0] < clock_period * SHORT_STRIDE_FRACTION:
        return None
    return float((len(strikes) - 1) / ((strikes[-1] - strikes[0]) / clock_period))


@dataclass
class Strides:
    """Strike times of both feet and what they say about the gait (one contact per foot per stride)."""

    right: np.ndarray
    left: np.ndarray
    stances_right: list[tuple[float, float]] = field(default_factory=list)
    stances_left: list[tuple[float, float]] = field(default_factory=list)
    short_strides: int = 0  # strides shorter than SHORT_STRIDE_FRACTION of the clock period
    non_alternating: int = 0  # consecutive strikes of one foot without a strike of the other between
    contacts_per_stride: dict[str, float | None] = field(default_factory=dict)

    @property
    def count(self) -> int:
        """Completed strides of the right foot (strikes − 1)."""
        return max(len(self.right) - 1, 0)

    @property
    def count_left(self) -> int:
        return max(len(self.left) - 1, 0)

    @property
    def double_contacts(self) -> int:
        return self.short_strides + self.non_alternating

    def whole_strides(self, after: float) -> tuple[float, float, int] | None:
        """(start, end, n) spanning the complete right strides that begin at or after `after`, or None
        when there is not one."""
        s = self.right[self.right >= after - 1e-12]
        if len(s) < 2:
            return None
        return float(s[0]), float(s[-1]), len(s) - 1


def strides(
    time: np.ndarray,
    vgrf_right: np.ndarray,
    vgrf_left: np.ndarray | None = None,
    clock_period: float | None = None,
    window_start: float | None = None,
) -> Strides:
    """Strikes of both feet (from their vertical ground forces, N), stride counts and double contacts.

    `clock_period` (s, the controller's gait cycle) sets what a too-short stride is; `window_start` (s)
    leaves the start-up transient out of the double-contact checks and contact rates."""
    time = np.asarray(time, dtype=float)
    sr_iv = stances(time, vgrf_right)
    right = _strikes(time, sr_iv)
    if vgrf_left is not None:
        sl_iv = stances(time, vgrf_left)
        left = _strikes(time, sl_iv)
    else:
        sl_iv, left = [], np.zeros(0)
    t0 = float(time[0]) if window_start is None else float(window_start)
    out = Strides(right, left, sr_iv, sl_iv)
    wr, wl = right[right >= t0], left[left >= t0]
    if clock_period and clock_period > 0:
        limit = SHORT_STRIDE_FRACTION * clock_period
        out.short_strides = int(np.sum(np.diff(wr) < limit) + (np.sum(np.diff(wl) < limit) if wl.size else 0))
        out.contacts_per_stride = {
            "right": per_cycle(wr, clock_period),
            "left": per_cycle(wl, clock_period) if vgrf_left is not None else None,
        }
    if vgrf_left is not None and wr.size and wl.size:
        seq = sorted([(t, 0) for t in wr] + [(t, 1) for t in wl])
        out.non_alternating = sum(1 for a, b in zip(seq, seq[1:], strict=False) if a[1] == b[1])
    return out

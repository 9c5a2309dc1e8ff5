"""Readable labels for the keys a report table shows: the metric registry (running.schema) first, then a
small table of words, so no internal key (``grf_peak_bw``, ``default_step``) reaches the page."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pyorchestrate.running.schema import Key, key_info

#: words and keys outside the registry: segments, joints, residual channels, run names, stages, goals
LABELS: dict[str, str] = {
    "HAT": "HAT",
    "thighR": "right thigh",
    "shankR": "right shank",
    "footR": "right foot",
    "thighL": "left thigh",
    "shankL": "left shank",
    "footL": "left foot",
    "overall": "all segments",
    "hip": "hip",
    "knee": "knee",
    "ankle": "ankle",
    "hipR": "right hip",
    "kneeR": "right knee",
    "ankleR": "right ankle",
    "hipL": "left hip",
    "kneeL": "left knee",
    "ankleL": "left ankle",
    "fx": "forward residual",
    "fy": "vertical residual",
    "mz": "HAT residual moment",
    "peak": "peak",
    "mean": "mean",
    "rms": "RMS",
    "work": "work",
    "peak_bw": "peak",
    "mean_bw": "mean",
    "work_J_per_stride": "work",
    "net_work_J_per_stride": "net work",
    "normal": "normal runner",
    "amputee": "amputee",
    "default_step": "default internal step",
    "half_step": "half internal step",
    "normal_gains": "normal-running gains",
    "normal_gate": "normal-running step check",
    "sach": "SACH coefficients",
    "sach_gate": "SACH step check",
    "sensitivity": "SACH stiffness sensitivity",
    "open_loop": "open loop",
    "impulse_balance": "impulse check",
    "summaries": "runs",
    "figures": "figures",
    "paper": "the paper's controller",
    "ocp": "optimal-control gait",
    "lower": "lower",
    "upper": "upper",
}

#: unit suffixes of keys outside the registry, longest first: (suffix, display unit)
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_J_per_stride", "J/stride"),
    ("_Nm_per_kg", "N.m/kg"),
    ("_rad2s", "rad²·s"),
    ("_Nm", "N.m"),
    ("_deg", "deg"),
    ("_pct", "%"),
    ("_bw", "BW"),
    ("_kg", "kg"),
    ("_N", "N"),
    ("_J", "J"),
    ("_s", "s"),
)
_WORDS = {"rms": "RMS", "grf": "GRF", "vgrf": "vGRF", "hat": "HAT", "bw": "BW", "sach": "SACH", "ga": "GA"}


def _humanise(key: str) -> tuple[str, str | None]:
    """(label, unit) of a key neither the registry nor LABELS know: unit from its suffix (None when it has
    none), words spaced."""
    unit = None
    for suffix, u in _SUFFIX_UNITS:
        if key.endswith(suffix) and len(key) > len(suffix):
            key, unit = key[: -len(suffix)], u
            break
    out = []
    for token in (t for t in re.split(r"[.\s]+", key) if t):
        info = key_info(token)
        if token in LABELS or info is not None:
            out.append(LABELS.get(token) or info.label)  # type: ignore[union-attr]
        else:
            out += [_WORDS.get(w.lower(), w) for w in token.split("_") if w]
    return " ".join(out), unit


def _part(key: str) -> tuple[str, str | None]:
    """(label, unit) of one key without dots; unit None when the part has none of its own (a segment or
    channel name: the parent's unit holds)."""
    info = key_info(key)
    if info is not None:
        return info.label, info.unit
    if key in LABELS:
        return LABELS[key], _humanise(key)[1]
    return _humanise(key)


def _compose(parts: list[tuple[str, str | None]], unit: str) -> tuple[list[str], str]:
    """The labels of the parts and the unit of the last part that has one (else `unit`)."""
    own = [u for _, u in parts if u is not None]
    return [lab for lab, _ in parts], own[-1] if own else unit


def describe(key: str) -> Key:
    """Label, unit and description of a (dotted) key: the registry's entry, else the longest registered
    prefix followed by the labels of the remaining parts ("tracking_rms_deg.thighR"); an FMU variable
    ("body.lThigh[1]", "sach.acoef") keeps its name."""
    key = str(key)
    info = key_info(key)
    if info is not None:
        return info
    parts = key.split(".")
    for n in range(len(parts) - 1, 0, -1):
        head = key_info(".".join(parts[:n]))
        if head is not None:
            labels, unit = _compose([_part(p) for p in parts[n:]], head.unit)
            return Key(", ".join([head.label, *labels]), unit, head.description)
    if "_" not in key and ("[" in key or not any(p in LABELS or key_info(p) for p in parts[1:])):
        return Key(key, "", "")
    labels, unit = _compose([_part(p) for p in parts], "")
    return Key(", ".join(labels), unit, "")


def unit_text(unit: str) -> str:
    """The unit as a table heading shows it ("%BW" → "% BW")."""
    return "% BW" if unit == "%BW" else unit


def label(key: str, *, with_unit: bool = True) -> str:
    """The readable label of a key, with its unit in brackets ("vGRF peak [BW]")."""
    k = describe(key)
    u = unit_text(k.unit)
    return f"{k.label} [{u}]" if with_unit and u else k.label


def scaled(key: str, value: Any) -> Any:
    """The value in its display unit: fractions of body weight with unit "%BW" times 100."""
    if describe(key).unit == "%BW" and isinstance(value, int | float) and not isinstance(value, bool):
        return 100.0 * value
    return value


@dataclass(frozen=True)
class Status:
    """A run's outcome as a table shows it: "completed", or "FAILED: <reasons>" (drawn red)."""

    text: str
    failed: bool

    def __str__(self) -> str:
        return self.text


def run_status(summary: Mapping) -> Status | None:
    """The outcome of a run summary (or a study row holding its keys): FAILED when the gait verdict is not
    "passed", the runner fell or the simulation failed; None when the mapping holds no status."""
    status = summary.get("status")
    verdict = summary.get("gait_verdict")
    fell = bool(summary.get("fell")) or status == "fell"
    if status is None and verdict is None and "fell" not in summary:
        return None
    reasons: list[str] = []
    if fell:
        t = summary.get("fall_time")
        why = summary.get("fall_reason")
        at = f" at {float(t):.2f} s" if isinstance(t, int | float) and math.isfinite(t) else ""
        reasons.append(f"fell{at}" + (f" ({why})" if why else ""))
    if status == "failed":
        reasons.append(f"simulation failed ({summary.get('error') or 'FMI error'})")
    failures = summary.get("gait_failures") or []
    if verdict is not None and verdict != "passed":
        more = [str(f) for f in failures if not (fell and str(f).startswith(("no fall", "fell")))]
        reasons += more if more or reasons else [f"gait {verdict}"]
    if reasons:
        return Status("FAILED: " + "; ".join(reasons), True)
    return Status(str(status) if status is not None else "passed", False)


def flatten(data: Mapping, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, value) of a nested mapping, nested dicts expanded; a nested "unit" entry (a residual
    channel's) is dropped, the registry gives the unit; a run's "status" becomes its Status."""
    out: list[tuple[str, Any]] = []
    status = run_status(data) if "status" in data else None
    for k, v in data.items():
        key = f"{prefix}{k}"
        if k == "unit" and prefix and isinstance(v, str) and len(data) > 1:
            continue
        if k == "status" and status is not None:
            out.append((key, status))
        elif isinstance(v, Mapping) and v:
            out += flatten(v, f"{key}.")
        else:
            out.append((key, v))
    return out


def records(items: Sequence[Any]) -> bool:
    """True for a list of mappings (a table of its own), e.g. at_bound's [{name, value, bound, side}]."""
    return bool(items) and all(isinstance(x, Mapping) for x in items)

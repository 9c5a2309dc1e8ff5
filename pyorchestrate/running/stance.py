"""Per-stance measures of a foot: its vertical-force shape (active peaks in every stance against the
data's), loading rate, the contact points' penetration and slip, and the mean stance curve against the
stance-normalised data (running_grf_stance.csv).

Loading rate: the average vertical loading rate of running biomechanics, the mean slope of the vertical
force between 20 % and 80 % of the impact peak (Milner et al. 2006, Med Sci Sports Exerc 38:323; the
definition of the meta-analysis Zadpoor & Nikooyan 2011, Clin Biomech 26:23). Where the force has no
impact peak, the first peak of the stance (then the active peak) takes its place.
"""

from __future__ import annotations

import functools

import numpy as np

from pyorchestrate.compat import trapezoid
from pyorchestrate.running import footpoints, grf

#: a local maximum of the stance force must stand out by this much (BW) to be the loading rate's peak
FIRST_PEAK_PROMINENCE_BW = 0.05
#: ... and reach this height (BW): a touch-down ripple below it is not a peak
FIRST_PEAK_MIN_BW = 0.3


def first_peak(f_bw: np.ndarray) -> int | None:
    """Index of the first peak of a stance's vertical force (BW, its samples): the impact peak where the
    force has one, else the active peak."""
    idx = grf.stance_peaks(f_bw, FIRST_PEAK_MIN_BW, FIRST_PEAK_PROMINENCE_BW)
    return int(idx[0]) if idx else None


def loading_rate(t: np.ndarray, f_bw: np.ndarray) -> float | None:
    """Average vertical loading rate (BW/s) of one stance (`t`, `f_bw` its samples): 0.6 × the first peak
    over the time from 20 % to 80 % of it (each crossing interpolated between samples)."""
    t, f = np.asarray(t, dtype=float), np.asarray(f_bw, dtype=float)
    i = first_peak(f)
    if i is None or i < 1:
        return None
    fp = f[i]

    def crossing(level: float) -> float:
        k = int(np.argmax(f[: i + 1] >= level))
        if k == 0:
            return float(t[0])
        return float(np.interp(level, [f[k - 1], f[k]], [t[k - 1], t[k]]))

    dt = crossing(0.8 * fp) - crossing(0.2 * fp)
    return 0.6 * fp / dt if dt > 0 else None


@functools.cache
def _stance_file() -> dict[str, np.ndarray]:
    """The columns of running_grf_stance.csv (read once)."""
    from pyorchestrate.data.gaitdata import dataset_path

    path = dataset_path("running_grf_stance.csv")
    lines = [
        ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.startswith("#")
    ]
    header = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    return {h: data[:, i] for i, h in enumerate(header)}


def stance_grf_data(speed: float) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The stance-normalised ground force of the data (running_grf_stance.csv, measured at 3.0 and 4.0 m/s):
    (% stance, mean, SD) with "vgrf" and "apgrf" in BW, linear in speed between them, clamped outside."""
    col = _stance_file()
    w = min(max(speed - 3.0, 0.0), 1.0)
    mean, sd = {}, {}
    for k in ("vgrf", "apgrf"):
        mean[k] = (1 - w) * col[f"{k}_bw_3p0ms_mean"] + w * col[f"{k}_bw_4p0ms_mean"]
        sd[k] = (1 - w) * col[f"{k}_bw_3p0ms_sd"] + w * col[f"{k}_bw_4p0ms_sd"]
    return col["pct_stance"].copy(), mean, sd


def data_peaks(speed: float) -> int:
    """Active peaks of the data's mean stance vGRF at `speed` (the shape every stance must have)."""
    _, mean, _ = stance_grf_data(speed)
    return grf.humps(mean["vgrf"])


def _stats(v: list[float]) -> dict[str, float] | None:
    return {"mean": float(np.mean(v)), "max": float(np.max(v))} if v else None


#: a contact point that touches down within this of the other one lands with it: a flat landing (s)
FLAT_LANDING_S = 2e-3
#: how long before the stance (vGRF above the stance threshold) a touchdown is looked for (s)
TOUCHDOWN_LEAD_S = 0.05


def fore_aft_impulses(t: np.ndarray, fx_N: np.ndarray, a: float, b: float, bw: float) -> tuple[float, float]:
    """(propulsive, braking) impulse of one stance [a, b] in BW·s: the integrals of the fore-aft force's
    positive and (as a positive number) negative part."""
    sel = (t >= a) & (t <= b)
    ts, fx = t[sel], fx_N[sel] / bw
    return float(trapezoid(np.maximum(fx, 0.0), ts)), float(-trapezoid(np.minimum(fx, 0.0), ts))


def landing(t: np.ndarray, points: dict[str, np.ndarray], a: float, b: float) -> str | None:
    """How one stance [a, b] lands: 'heel' or 'toe' when that contact point touches the ground first by
    more than FLAT_LANDING_S, 'flat' when both touch within it; None when neither touches."""
    sel = (t >= a - TOUCHDOWN_LEAD_S) & (t <= b)
    first = {}
    for name in ("heel", "toe"):
        down = np.flatnonzero(points[name][sel, 1] < 0.0)
        first[name] = t[sel][down[0]] if down.size else None
    heel, toe = first["heel"], first["toe"]
    if heel is None and toe is None:
        return None
    if toe is None or (heel is not None and heel < toe - FLAT_LANDING_S):
        return "heel"
    if heel is None or toe < heel - FLAT_LANDING_S:
        return "toe"
    return "flat"


def per_stance(
    t: np.ndarray,
    vgrf_N: np.ndarray,
    full: list[tuple[float, float]],
    bw: float,
    points: dict[str, np.ndarray] | None,
    speed: float | None,
    apgrf_N: np.ndarray | None = None,
) -> dict:
    """Over every complete stance `full` of one foot: active peaks (min and max per stance, and how many
    stances differ from the data's count at `speed`), the largest stance peak (BW), loading rate (BW/s;
    mean and largest), penetration and slip (mm; mean and largest per contact point, `points` from
    `footpoints.contact_points`), the mean stance curve's fraction inside the stance-normalised data's
    ±2 SD band, the propulsive and braking impulses (BW·s, mean per stance, from `apgrf_N`) and how each
    stance lands (heel, flat or toe first, from the contact points)."""
    out: dict = {}
    if not full or not bw:
        return out
    curves = np.array([grf.fold(t, vgrf_N, a, b) / bw for a, b in full])
    out["stance_peak_max_bw"] = float(curves.max())
    peaks = [grf.humps(c) for c in curves]
    out["peaks_min"], out["peaks_max"] = int(min(peaks)), int(max(peaks))
    rates = []
    for a, b in full:
        sel = (t >= a) & (t <= b)
        r = loading_rate(t[sel], vgrf_N[sel] / bw)
        if r is not None:
            rates.append(r)
    out["loading_rate_bw_s"] = _stats(rates)
    if apgrf_N is not None:
        imp = [fore_aft_impulses(t, apgrf_N, a, b, bw) for a, b in full]
        out["impulse_propulsive_bw_s"] = float(np.mean([p for p, _ in imp]))
        out["impulse_braking_bw_s"] = float(np.mean([q for _, q in imp]))
    if points is not None:
        lands = [landing(t, points, a, b) for a, b in full]
        counts = {k: sum(x == k for x in lands) for k in ("heel", "flat", "toe")}
        out["landing"] = counts
        out["heel_first_fraction"] = counts["heel"] / len(full)
        for name in footpoints.POINTS:
            got = [footpoints.stance_contact(t, points[name], a, b) for a, b in full]
            out[f"penetration_mm_{name}"] = _stats([p for p, _ in got])
            out[f"slip_mm_{name}"] = _stats([s for _, s in got])
    if speed is not None:
        _, mean, sd = stance_grf_data(speed)
        data = data_peaks(speed)
        out["peaks_data"] = data
        out["stances_off_shape"] = int(sum(p != data for p in peaks))
        out["band_fraction_stance"] = grf.band_fraction(curves.mean(axis=0), mean["vgrf"], sd["vgrf"], 2.0)
    return out

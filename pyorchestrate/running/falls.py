"""What a fall is: the hip below a fraction of its initial height, the HAT beyond an angle from vertical,
or a body state that is not finite. One rule, used by the co-simulation's detector and every evaluator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FallRule:
    """`min_hip_height` (m) if given, else `hip_fraction` × the initial hip height; `max_hat_deg` from
    the upward vertical."""

    hip_fraction: float = 0.6
    min_hip_height: float | None = None
    max_hat_deg: float = 60.0

    def threshold(self, y0: float) -> float:
        return self.min_hip_height if self.min_hip_height is not None else self.hip_fraction * y0

    def first(self, y: np.ndarray, phi: np.ndarray, threshold: float) -> int | None:
        """Index of the first sample that is a fall, or None (NaN counts as a fall)."""
        lim = math.radians(self.max_hat_deg)
        ok = (y >= threshold) & (phi >= -lim) & (phi <= lim)
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if bad.size else None

    def reason(self, y: float, phi: float, threshold: float) -> str | None:
        """Why (y, phi) is a fall, or None."""
        lim = math.radians(self.max_hat_deg)
        if not (math.isfinite(y) and math.isfinite(phi)):
            return "non-finite body state"
        if y < threshold:
            return f"hip height {y:.3f} m below {threshold:.3f} m"
        if abs(phi) > lim:
            return f"HAT angle {math.degrees(phi):.1f} deg beyond ±{self.max_hat_deg:.0f} deg"
        return None

"""What differs between the numpy versions pyproject.toml admits (numpy >= 1.24)."""

from __future__ import annotations

import numpy as np

#: numpy >= 2.0 names it trapezoid; 1.x has only trapz
trapezoid = getattr(np, "trapezoid", None) or np.trapz

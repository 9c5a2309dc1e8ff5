"""The body's weight: gravity and the segment masses summed, the one definition every layer uses."""

from __future__ import annotations

from collections.abc import Callable

#: gravitational acceleration (m/s²), the Body model's default `g`
G = 9.81
#: the Body's segment masses (kg) whose sum is the body mass (prosthetic segments included)
BODY_MASSES = ("mHAT", "mThigh[1]", "mThigh[2]", "mShank[1]", "mShank[2]", "mFoot[1]", "mFoot[2]")


def body_mass(get: Callable[[str], float | None], body: str = "body") -> float | None:
    """Σ segment masses (kg) from a getter of "body.mHAT", ... (`body` = "" for bare names), or None if
    one is missing."""
    masses = [get(f"{body}.{m}" if body else m) for m in BODY_MASSES]
    if any(m is None for m in masses):
        return None
    return float(sum(float(m) for m in masses))  # type: ignore[arg-type]


def body_weight(get: Callable[[str], float | None], body: str = "body", g: float = G) -> float | None:
    """Total body weight (N): `body_mass` × the body's |g| (its parameter, else `g`), or None."""
    mass = body_mass(get, body)
    if mass is None:
        return None
    gv = get(f"{body}.g" if body else "g")
    return mass * abs(float(gv) if gv is not None else g)


def mass_from_weight(body_weight_N: float | None) -> float | None:
    """Body mass (kg) of a body weight (N), or None without one."""
    return body_weight_N / G if body_weight_N else None

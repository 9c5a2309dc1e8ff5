"""Body FMU on the ground: a drop onto both feet with stiff joint channels, impulse-momentum balance, outputs.

The Body is dropped 1 cm onto flat feet, with every joint held at its pose by impedance channels (tau0 = 0,
k, b, latch fixed at the pose). It must settle standing (no fall, no residual motion), its feet must not slide,
and the impulse of gravity plus all ground forces (integrated from the grfR/grfL outputs at 0.1 ms) must
equal the change of the momentum output.
"""

from __future__ import annotations

import numpy as np
import pytest
from make_reference_csvs import (
    BODY_OUTPUTS,
    LEG_LENGTH_SHANK,
    LEG_LENGTH_THIGH,
    Fmu,
    expand,
    fmu_path,
    held_joint_inputs,
    run_cs,
    stand_params,
)


@pytest.fixture(scope="session")
def body() -> Fmu:
    """The built Body FMU (skips with the reason when fmus/Body.fmu has not been built)."""
    if not fmu_path("Body").exists():
        pytest.skip("fmus/Body.fmu is missing: run `make fmus`")
    f = Fmu("Body")
    yield f
    f.cleanup()


@pytest.fixture(scope="module")
def drop(body: Fmu) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, float]]:
    """5 s after a 1 cm drop, recorded every 0.1 ms (the default internal step)."""
    pose = stand_params(0.01)
    held = held_joint_inputs(pose, k=1e4, b=100.0)
    outs = [*BODY_OUTPUTS, "momentum[1]", "momentum[2]", "contactR", "contactL", "com[1]", "com[2]"]
    t, rec = run_cs(body, 5.0, 1e-4, pose, lambda t, last: held, outs)
    return t, rec, pose


def _ankle_x(rec: dict[str, np.ndarray], side: int) -> np.ndarray:
    """Ankle x of side 0 (R) / 1 (L) from the coordinates and the default segment lengths."""
    th, sh = (4, 5) if side == 0 else (7, 8)
    return (
        rec["q[1]"] + LEG_LENGTH_THIGH * np.sin(rec[f"q[{th}]"]) + LEG_LENGTH_SHANK * np.sin(rec[f"q[{sh}]"])
    )


def _mass(body: Fmu) -> float:
    return body.start("mHAT") + sum(
        body.start(f"{n}[{s}]") for n in ("mThigh", "mShank", "mFoot") for s in (1, 2)
    )


def test_drop_comes_to_rest_standing(body: Fmu, drop) -> None:
    """After the drop the body settles on both feet, upright, close to its pose, carrying its weight.

    The stiff-jointed body rocks on its heel/toe pads in a weakly damped mode (about 8 rad/s, damping ratio
    about 0.05, docs/models.md), so "at rest" means: motion decayed below 1 cm/s (rad/s) and still decaying.
    """
    t, rec, pose = drop
    n = len(t)
    vmax_mid = max(np.max(np.abs(rec[q][n // 2 - 5000 : n // 2])) for q in expand("qd", 9))
    vmax = max(np.max(np.abs(rec[q][-5000:])) for q in expand("qd", 9))
    assert vmax < 1e-2, f"still moving: max |qd| = {vmax:.2e} over the last 0.5 s"
    assert vmax < 0.6 * vmax_mid, f"motion not decaying: {vmax_mid:.2e} -> {vmax:.2e}"
    for j in range(3, 10):
        assert abs(rec[f"q[{j}]"][-1] - pose[f"q[{j}]"]) < 0.01, f"segment angle q[{j}] drifted"
    assert rec["contactR"][-1] == 1 and rec["contactL"][-1] == 1
    weight = _mass(body) * body.start("g")
    assert rec["grfR[2]"][-1] + rec["grfL[2]"][-1] == pytest.approx(weight, rel=1e-3)
    # the centre of pressure lies between heel and toe of each foot
    for side, cop in enumerate(("copR", "copL")):
        assert body.start("heelX[1]") < rec[cop][-1] - _ankle_x(rec, side)[-1] < body.start("toeX[1]")


def test_feet_do_not_slide(drop) -> None:
    """The ankles creep < 3 mm during the landing (regularised friction) and < 1 mm once landed (t > 0.5 s)."""
    t, rec, _ = drop
    first = int(np.argmax((rec["contactR"] > 0) | (rec["contactL"] > 0)))
    landed = int(round(0.5 / (t[1] - t[0])))
    for s in (0, 1):
        ankle_x = _ankle_x(rec, s)
        slide = np.max(np.abs(ankle_x[first:] - ankle_x[first]))
        assert slide < 3e-3, f"{'RL'[s]} ankle slid {slide * 1e3:.2f} mm after touchdown"
        creep = np.ptp(ankle_x[landed:])
        assert creep < 1e-3, f"{'RL'[s]} ankle crept {creep * 1e3:.2f} mm after landing"


def test_ground_impulse_equals_momentum_change(body: Fmu, drop) -> None:
    """From just before touchdown to rest: gravity + ground impulse = momentum change, within 1 %."""
    t, rec, _ = drop
    first = int(np.argmax((rec["contactR"] > 0) | (rec["contactL"] > 0)))
    a = first - 1
    sl = slice(a, None)
    dt = t[1] - t[0]
    weight = _mass(body) * body.start("g")
    fx = rec["grfR[1]"][sl] + rec["grfL[1]"][sl]
    fy = rec["grfR[2]"][sl] + rec["grfL[2]"][sl] - weight
    jx = np.trapezoid(fx, dx=dt)
    jy = np.trapezoid(fy, dx=dt)
    dpx = rec["momentum[1]"][-1] - rec["momentum[1]"][a]
    dpy = rec["momentum[2]"][-1] - rec["momentum[2]"][a]
    assert abs(dpy) > 20.0, "the drop should bring in a clear vertical momentum"
    assert abs(jy - dpy) < 0.01 * abs(dpy), f"vertical impulse {jy:.3f} vs momentum change {dpy:.3f} N.s"
    assert abs(jx - dpx) < 0.01 * abs(dpy), f"horizontal impulse {jx:.3f} vs momentum change {dpx:.3f} N.s"


def test_outputs_in_flight_and_on_ground(body: Fmu, drop) -> None:
    """In the air: no contact, zero GRF, COP at the ankle; energy is conserved until touchdown."""
    t, rec, _ = drop
    first = int(np.argmax((rec["contactR"] > 0) | (rec["contactL"] > 0)))
    assert first > 10
    air = slice(0, first)
    assert np.all(rec["grfR[2]"][air] == 0) and np.all(rec["grfL[2]"][air] == 0)
    assert np.allclose(rec["copR"][air], _ankle_x(rec, 0)[air], atol=1e-12)
    assert np.allclose(rec["copL"][air], _ankle_x(rec, 1)[air], atol=1e-12)
    e = rec["energy"][air]
    assert np.max(np.abs(e - e[0])) < 1e-8 * e[0]
    # the drop dissipates energy: the final energy is below the initial one by about m g (drop + sink)
    assert rec["energy"][-1] < rec["energy"][0] - 0.5 * _mass(body) * body.start("g") * 0.01

"""Pure-Python slaves with known dynamics, for testing the master without FMUs."""

from __future__ import annotations

from pyorchestrate.cosim.mock import MockSlave


def source(name: str = "src", slope: float = 1.0) -> MockSlave:
    """y(t) = slope·t; no inputs."""
    return MockSlave(name, {}, ["y"], {"slope": slope}, output_fn=lambda t, s, u, p: {"y": p["slope"] * t})


def gain(name: str, k: float, offset: float = 0.0) -> MockSlave:
    """y = k·u + offset, direct feedthrough."""
    return MockSlave(
        name,
        {"u": 0.0},
        ["y"],
        {"k": k, "offset": offset},
        output_fn=lambda t, s, u, p: {"y": p["k"] * u["u"] + p["offset"]},
        feedthrough={"y": ["u"]},
    )


def delay(name: str) -> MockSlave:
    """One-step delay: y(t_{n+1}) = u(t_n), y(t0) = 0; no feedthrough."""
    return MockSlave(
        name,
        {"u": 0.0},
        ["y"],
        state0=lambda p: {"x": 0.0},
        step=lambda t, h, s, u, p: {"x": u["u"]},
        output_fn=lambda t, s, u, p: {"y": s["x"]},
    )


def integrator(name: str, x0: float = 0.0) -> MockSlave:
    """Explicit Euler x' = u; output x (no feedthrough)."""
    return MockSlave(
        name,
        {"u": 0.0},
        ["x"],
        {"x0": x0},
        state0=lambda p: {"x": p["x0"]},
        step=lambda t, h, s, u, p: {"x": s["x"] + h * u["u"]},
        output_fn=lambda t, s, u, p: {"x": s["x"]},
    )


def latch_body(name: str = "body") -> MockSlave:
    """A unit with the body's latch pattern: input q0 must equal its own output q at the step start.

    x' = f with f = tau0 − k·(x − q0) evaluated at the step start (Euler), so with the latch connected the
    stiffness term vanishes at the communication point; output `err` = x − q0 (feedthrough from q0)."""
    return MockSlave(
        name,
        {"tau0": 0.0, "k": 0.0, "q0": 0.0},
        ["q", "err"],
        state0=lambda p: {"x": 1.0},
        step=lambda t, h, s, u, p: {"x": s["x"] + h * (u["tau0"] - u["k"] * (s["x"] - u["q0"]))},
        output_fn=lambda t, s, u, p: {"q": s["x"], "err": s["x"] - u["q0"]},
        feedthrough={"err": ["q0"]},
    )


def pd_controller(name: str = "ctrl", K: float = 4.0, ref: float = 0.0) -> MockSlave:
    """tau0 = K·(ref − q), k = K: the impedance channel of a PD law (feedthrough from q)."""
    return MockSlave(
        name,
        {"q": 0.0},
        ["tau0", "k"],
        {"K": K, "ref": ref},
        output_fn=lambda t, s, u, p: {"tau0": p["K"] * (p["ref"] - u["q"]), "k": p["K"]},
        feedthrough={"tau0": ["q"]},
    )

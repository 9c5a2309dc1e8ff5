"""Write the shipped SSP systems (normal.ssd, amputee_right.ssd and their .ssv parameter sets).

    .venv/bin/python systems/make_systems.py

The wiring follows docs/interfaces.md. The parameter sets are the tuned gait of a 70 kg, 1.75 m male at
3.0 m/s (pyorchestrate.gait.gait_parameters, shipped presets, docs/gait.md) on top of what the monolithic
oracle models set (modelica/ProstheticRunning/Systems/Monolithic*.mo: the running start pose, the
prosthesis' masses), so `pyorchestrate run systems/normal.ssd` runs the tuned gait. Rerun this script
whenever the presets change.
"""

from __future__ import annotations

from pathlib import Path

from pyorchestrate.cosim.ssp import Ssd, SsdBinding, SsdComponent, SsdConnection, SsdConnector, write_ssd

HERE = Path(__file__).resolve().parent

# initial running pose and velocities at t = 0 (as in MonolithicNormal.mo / MonolithicAmputee.mo)
Q0 = [0.0, 0.90730, -0.17890, 0.37608, 0.16231, 0.16192, -0.23446, -1.12653, -1.40056]
QD0 = [3.0, -0.20710, -0.28827, -0.18718, -2.59708, -2.84104, 3.12395, -6.57128, -4.94397]
# right-leg prosthesis: residual shank + socket + pylon, prosthetic foot (MonolithicAmputee.mo, docs/models.md)
PROSTHETIC_RIGHT = {
    "mShank[1]": 2.3,
    "cShank[1]": 0.165,
    "IShank[1]": 0.025,
    "mFoot[1]": 0.6,
    "IFoot[1]": 0.0025,
}


def vec(name: str, n: int) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, n + 1)]


def body_start() -> dict[str, float]:
    values = {f"q[{i + 1}]": v for i, v in enumerate(Q0)}
    values.update({f"qd[{i + 1}]": v for i, v in enumerate(QD0)})
    return values


def wire(conns: list[SsdConnection], a: str, outs: list[str], b: str, ins: list[str]) -> None:
    assert len(outs) == len(ins)
    conns.extend(SsdConnection(a, o, b, i) for o, i in zip(outs, ins, strict=True))


def finish(name: str, description: str, comps: list[tuple[str, str, dict[str, float]]], conns) -> Ssd:
    components = []
    for unit, fmu, params in comps:
        kinds: dict[str, str] = {}
        for c in conns:
            if c.end_element == unit:
                kinds.setdefault(c.end_connector, "input")
            if c.start_element == unit:
                kinds.setdefault(c.start_connector, "output")
        bindings = [SsdBinding(source=f"{name}_{unit}.ssv", values=params)] if params else []
        components.append(
            SsdComponent(
                name=unit,
                source=f"../fmus/{fmu}.fmu",
                connectors=[
                    SsdConnector(n, k) for k0 in ("input", "output") for n, k in kinds.items() if k == k0
                ],
                bindings=bindings,
            )
        )
    return Ssd(name, components, conns, start_time=0.0, stop_time=5.0, description=description)


def common_wiring(conns: list[SsdConnection], joints: list[int]) -> None:
    """Body latch, residual loop, body → controller (joints, trunk, foot loads), controller → body for the given joints."""
    wire(conns, "body", vec("q", 9), "body", vec("q0", 9))  # the impedance latch, explicit
    wire(conns, "body", vec("qd", 9), "body", vec("qd0", 9))
    wire(conns, "body", vec("theta", 6), "controller", vec("theta", 6))
    wire(conns, "body", vec("omega", 6), "controller", vec("omega", 6))
    # trunk angle/rate and the feet's vertical loads: the controller's stance-hip trunk law and gait clock
    wire(
        conns,
        "body",
        ["q[3]", "qd[3]", "grfR[2]", "grfL[2]"],
        "controller",
        ["phiHAT", "phidHAT", "loadR", "loadL"],
    )
    wire(conns, "body", vec("q", 9), "residual", vec("q", 9))
    wire(conns, "body", vec("qd", 9), "residual", vec("qd", 9))
    for ch in ("res0", "kres", "bres"):
        wire(conns, "residual", vec(ch, 3), "body", vec(ch, 3))
    for ch in ("tau0", "k", "b"):
        names = [f"{ch}[{j}]" for j in joints]
        wire(conns, "controller", names, "body", names)


# How the Body integrates in the shipped systems: ROS3 (L-stable Rosenbrock, order 3; wrapper parameter
# `integrator` = 2) at 0.5 ms. Measured over 8 s against RK4 at 12.5-25 us (numbers in
# docs/build.md "Stiff integrators" and docs/models.md): largest segment-angle RMS difference 1e-4 deg
# (normal) / 3e-4 deg (amputee), impulse-momentum error < 3e-5 BW T, 3.5x faster than RK4 at the step
# where RK4's contact forces converge (RK4 at 100 us is unstable on the light foot's contact mode).
BODY_INTEGRATION = {"integrator": 2.0, "internalStepSize": 5e-4}


def tuned(amputation: str | None) -> dict[str, dict[str, float]]:
    """The gait preset's parameters per unit (pyorchestrate.gait), with the Body's integration settings."""
    from pyorchestrate.gait import gait_parameters

    per: dict[str, dict[str, float]] = {"body": dict(BODY_INTEGRATION)}
    for name, value in gait_parameters(3.0, amputation=amputation).items():
        unit, _, var = name.partition(".")
        per.setdefault(unit, {})[var] = float(value)
    return per


def normal() -> Ssd:
    conns: list[SsdConnection] = []
    common_wiring(conns, [1, 2, 3, 4, 5, 6])
    p = tuned(None)
    return finish(
        "normal",
        "Normal runner: 7-segment body, PD joint controller on all six joints, pelvis residual actuators",
        [
            ("body", "Body", {**body_start(), **p.get("body", {})}),
            ("controller", "JointController", p.get("controller", {})),
            ("residual", "ResidualUnit", p.get("residual", {})),
        ],
        conns,
    )


def amputee_right() -> Ssd:
    conns: list[SsdConnection] = []
    common_wiring(conns, [1, 2, 4, 5, 6])
    for unit in ("sach", "lock"):
        wire(conns, "body", ["theta[3]", "omega[3]"], unit, ["theta", "omega"])
    wire(conns, "sach", ["tau0", "k", "b"], "ankle_sum", ["tau0_1", "k_1", "b_1"])
    wire(conns, "lock", ["tau0", "k", "b"], "ankle_sum", ["tau0_2", "k_2", "b_2"])
    wire(conns, "ankle_sum", ["tau0", "k", "b"], "body", ["tau0[3]", "k[3]", "b[3]"])
    p = tuned("right")
    body = body_start()
    body.update(PROSTHETIC_RIGHT)
    body.update(p.get("body", {}))
    return finish(
        "amputee_right",
        "Right below-knee amputee: prosthetic right shank and foot, SACH spring + range lock summed on the right "
        "ankle channel, controller on the five healthy joints (enable[3] = 0), pelvis residual actuators",
        [
            ("body", "Body", body),
            ("controller", "JointController", {**p.get("controller", {}), "enable[3]": 0.0}),
            ("residual", "ResidualUnit", p.get("residual", {})),
            ("sach", "SACHSpring", p.get("sach", {})),
            ("lock", "LockUnit", p.get("lock", {})),
            ("ankle_sum", "ChannelSum2", {}),
        ],
        conns,
    )


def main() -> None:
    for ssd in (normal(), amputee_right()):
        write_ssd(ssd, HERE / f"{ssd.name}.ssd")
        print("wrote", HERE / f"{ssd.name}.ssd")


if __name__ == "__main__":
    main()

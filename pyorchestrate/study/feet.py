"""The prosthetic feet the study compares, each a unit that takes the place of the system's `sach`
(`--replace sach=fmus/<X>.fmu`) and a shipped scenario whose GA tunes it."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

UNIT = "sach"  # the ankle unit's name in systems/amputee_right.ssd


@dataclass(frozen=True)
class Foot:
    key: str  # folder and row name
    label: str
    fmu: str | None  # manifest name of its FMU; None: the system's own unit (SACHSpring)
    scenario: str  # shipped scenario of its GA
    own_gait: bool = False  # True: a gait synthesised with this foot in the dynamics (`gait --foot`)

    def replace(self) -> dict[str, str] | None:
        """The `replace=` map for a Simulation (None for the system's own foot)."""
        if self.fmu is None:
            return None
        from pyorchestrate import resources

        return {UNIT: str(resources.fmu(self.fmu))}

    def parameters(self, base: Mapping[str, float]) -> dict[str, float]:
        """`base` without the SACH's values when this foot is another unit (they would not apply)."""
        if self.fmu is None:
            return dict(base)
        return {k: v for k, v in base.items() if not k.startswith(f"{UNIT}.")}


SACH = Foot("sach", "SACH (foam heel)", None, "sach.toml")
ESR = Foot("esr", "ESR foot (carbon keel)", "ESRFoot", "esr.toml")
POWERED = Foot("powered", "powered ankle", "PoweredAnkle", "powered.toml")
#: the ESR foot on the gait synthesised with it (the best gait this foot allows); the powered ankle (a state and
#: the foot load) cannot be put into the optimal control, so it has no such row
ESR_OWN = Foot("esr_own", "ESR foot, its own gait", "ESRFoot", "esr.toml", own_gait=True)
FEET = (SACH, ESR, POWERED)
OWN_GAIT_FEET = (ESR_OWN,)

"""The result of one stride OCP: node trajectories, forces, the inputs that produced them and diagnostics.

Nodes t_k = k T / N, k = 0..N-1, on a cyclic grid: node N is node 0 with x_hip advanced by speed * T. The
object is stored as one .npz (arrays plus a JSON string for the dictionaries) so that it can be re-checked,
plotted or exported to controller parameters later without re-solving.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from pyorchestrate.ocp.model import joint_angles
from pyorchestrate.running.body import body_mass as sum_masses

_ARRAYS = ("t", "q", "qd", "qdd", "tau", "res", "grfR", "grfL", "contact")
_META = (
    "stride_time",
    "speed",
    "body",
    "amputation",
    "prosthesis",
    "foot",
    "success",
    "status",
    "diagnostics",
)


@dataclass
class StrideSolution:
    """One periodic running stride. Units SI; q, qd, qdd in Body order (x, y, phi_HAT, thigh/shank/foot R, L)."""

    t: np.ndarray  # (N,) s
    q: np.ndarray  # (N, 9) m, rad
    qd: np.ndarray  # (N, 9)
    qdd: np.ndarray  # (N, 9)
    tau: np.ndarray  # (N, 6) N.m, joint order hipR, kneeR, ankleR, hipL, kneeL, ankleL
    res: np.ndarray  # (N, 3) residual x force [N], y force [N], HAT moment [N.m]
    grfR: np.ndarray  # (N, 2) N, right-foot ground reaction force (x, y)
    grfL: np.ndarray  # (N, 2) N
    contact: np.ndarray  # (N, 2) bool, vertical force above the contact threshold (R, L)
    stride_time: float
    speed: float
    body: dict[str, float]  # every Body parameter used
    amputation: str | None = None
    prosthesis: dict[str, float] = field(default_factory=dict)  # sach.* / lock.* of the passive right ankle
    foot: str = "SACHSpring"  # the foot unit in the dynamics (ocp.model.PASSIVE_FEET)
    success: bool = False
    status: str = ""
    diagnostics: dict = field(default_factory=dict)  # IPOPT stages, objective terms, settings, notes
    targets: dict[str, np.ndarray] = field(default_factory=dict)  # Targets.as_arrays()

    @property
    def n(self) -> int:
        """Number of nodes (= intervals) over the stride."""
        return int(self.t.size)

    @property
    def mass(self) -> float:
        """Body mass (kg): sum of the segment masses."""
        return float(sum_masses(self.body.get, body=""))

    @property
    def body_weight(self) -> float:
        """Body weight (N)."""
        return self.mass * self.body["g"]

    @property
    def theta(self) -> np.ndarray:
        """Model-convention joint angles (N, 6), rad."""
        return joint_angles(self.q)

    @property
    def omega(self) -> np.ndarray:
        """Model-convention joint angular velocities (N, 6), rad/s."""
        return joint_angles(self.qd)

    def to_npz(self, path: str | Path) -> Path:
        """Write the solution to `path` (.npz); `from_npz` reads it back."""
        path = Path(path)
        meta = {k: getattr(self, k) for k in _META}
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        arrays.update({f"target_{k}": v for k, v in self.targets.items()})
        np.savez(path, meta=np.array(json.dumps(meta, default=_json_default)), **arrays)
        return path

    @classmethod
    def from_npz(cls, path: str | Path) -> StrideSolution:
        """Read a solution written by `to_npz`."""
        with np.load(Path(path), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: np.array(z[k]) for k in _ARRAYS}
            targets = {k[len("target_") :]: np.array(z[k]) for k in z.files if k.startswith("target_")}
        arrays["contact"] = arrays["contact"].astype(bool)
        names = {f.name for f in fields(cls)}
        return cls(**arrays, **{k: v for k, v in meta.items() if k in names}, targets=targets)


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON-able: {type(obj).__name__}")

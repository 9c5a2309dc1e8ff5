"""The running layer: the one definition of foot contacts and strides (`contacts`), falls (`falls`),
tracking errors both clock- and strike-aligned (`tracking`), the pelvis residual channels (`residuals`),
ground forces (`grf`), impulse balance and joint work (`balance`), gates and the gait verdict (`gates`),
and the summary that combines them (`summary`, keys in `schema`). `Simulation` runs a runner's system on
the co-simulation core with these observers."""

from pyorchestrate import resources  # noqa: F401  shipped system names and the FMU folder, for the core
from pyorchestrate.running.gates import GAIT_LOST_DEG
from pyorchestrate.running.simulation import RunResult, Simulation, prosthetic_joints
from pyorchestrate.running.summary import summarize
from pyorchestrate.running.trajectory import RunInfo, Trajectory

__all__ = [
    "GAIT_LOST_DEG",
    "RunInfo",
    "RunResult",
    "Simulation",
    "Trajectory",
    "prosthetic_joints",
    "summarize",
]

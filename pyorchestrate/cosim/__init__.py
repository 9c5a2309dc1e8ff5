"""A generic FMI 2.0 co-simulation core (libcosim's terms): slaves (`fmi`), SSP systems (`ssp`, `system`),
inputs from outside (`manipulators`), algorithms (`algorithms`), the execution plan and loop
(`execution`, with the compiled loop in `native`), observers (`observer`) and `Simulation`. It knows
nothing of running; `pyorchestrate.running` builds on it."""

from pyorchestrate.cosim.algorithms import Algorithm, GaussSeidel, Jacobi
from pyorchestrate.cosim.execution import Execution, ExecutionReport, step_count
from pyorchestrate.cosim.fmi import FMIError, FmuSlave, Slave
from pyorchestrate.cosim.mock import MockSlave
from pyorchestrate.cosim.observer import Observer, ObserverContext, Recorder
from pyorchestrate.cosim.simulation import RunResult, Simulation

__all__ = [
    "Algorithm",
    "GaussSeidel",
    "Jacobi",
    "Execution",
    "ExecutionReport",
    "FMIError",
    "FmuSlave",
    "MockSlave",
    "Observer",
    "ObserverContext",
    "Recorder",
    "RunResult",
    "Simulation",
    "Slave",
    "step_count",
]

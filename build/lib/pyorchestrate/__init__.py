"""pyorchestrate: FMI co-simulation of human running with and without a below-knee prosthesis."""

__version__ = "0.1.0"

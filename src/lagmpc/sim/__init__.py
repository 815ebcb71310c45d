"""Simulation harness: the controller and plant protocols, the linear plant, closed-loop
simulation and generic metrics (no vehicle defaults)."""

from .metrics import RunMetrics, compute_metrics
from .plant import LinearPlant
from .protocols import Controller, Plant
from .simulate import ExitStatus, SimulationResult, simulate

__all__ = ["Controller", "ExitStatus", "LinearPlant", "Plant", "RunMetrics", "SimulationResult",
           "compute_metrics", "simulate"]

"""Controllers: the design (:class:`LaguerreMPC`, :class:`ClassicalMPC`), the one definition of
the online step (:class:`OnlineQP`), its compiled copy (:class:`CompiledMPC`), baselines, and
the settings, state and result types they share."""

from .baselines import ClippedMPC, LQRController
from .compiled import CompiledMPC
from .flight import FlightController, FlightStep, OutputMap
from .laguerre_mpc import ClassicalMPC, LaguerreMPC
from .online import OnlineQP, feedback_state
from .types import (
    ControllerState,
    Fallback,
    Method,
    OnFailure,
    QPFailureError,
    SolverSettings,
    StepResult,
)

__all__ = [
    "ClassicalMPC",
    "ClippedMPC",
    "CompiledMPC",
    "ControllerState",
    "Fallback",
    "FlightController",
    "FlightStep",
    "LQRController",
    "LaguerreMPC",
    "Method",
    "OnFailure",
    "OnlineQP",
    "OutputMap",
    "QPFailureError",
    "SolverSettings",
    "StepResult",
    "feedback_state",
]

"""lagmpc: constrained Laguerre-function model predictive control.

Wang's formulation (Wang 2009, ch. 3) with Hildreth's QP method and an exact fallback, plus
the quadrotor application of Sharma et al. (AIR 2021) in :mod:`lagmpc.quadrotor`.
"""

from .constraints import ConstraintSet, InputBounds, StateBound
from .control.laguerre_mpc import (
    ClassicalMPC,
    Fallback,
    LaguerreMPC,
    QPFailureError,
    SolverSettings,
    StepResult,
)
from .laguerre import LaguerreBasis, laguerre_functions, laguerre_network
from .model import AugmentedModel, DiscreteModel, as_discrete_model, augment, c2d_zoh
from .prediction import Prediction, build_prediction
from .qp import ExactSolver, HildrethSolver, QPResult, QPStatus

__version__ = "0.1.0"

__all__ = [
    "AugmentedModel",
    "ClassicalMPC",
    "ConstraintSet",
    "DiscreteModel",
    "ExactSolver",
    "Fallback",
    "HildrethSolver",
    "InputBounds",
    "LaguerreBasis",
    "LaguerreMPC",
    "Prediction",
    "QPFailureError",
    "QPResult",
    "QPStatus",
    "SolverSettings",
    "StateBound",
    "StepResult",
    "__version__",
    "as_discrete_model",
    "augment",
    "build_prediction",
    "c2d_zoh",
    "laguerre_functions",
    "laguerre_network",
]

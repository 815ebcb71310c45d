"""Dense QP solvers behind one interface: ``Solver(E, M, ...).solve(F, gamma, warm_start=)``."""

from .active_set import ActiveSetSolver
from .hildreth import HildrethSolver
from .result import QPResult, QPStatus

__all__ = ["ActiveSetSolver", "HildrethSolver", "QPResult", "QPStatus"]

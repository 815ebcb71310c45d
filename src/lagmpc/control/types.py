"""Settings, state and result types shared by the controllers."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from ..qp import QPStatus
from ..validation import FloatArray, as_bool, as_int, as_positive_float, reject_unknown

__all__ = [
    "ControllerState",
    "DesignProperties",
    "Fallback",
    "Method",
    "OnFailure",
    "QPFailureError",
    "SolverSettings",
    "StepResult",
]


class QPFailureError(RuntimeError):
    """Raised by a controller's ``step`` when ``on_failure="raise"`` and the QP fails."""


class Method(enum.Enum):
    """The primary QP solver of a controller."""

    ACTIVE_SET = "active-set"
    """Goldfarb and Idnani's dual active-set method (:class:`~lagmpc.qp.ActiveSetSolver`),
    exact, warm-started from the previous step's active rows."""
    HILDRETH = "hildreth"
    """The seed paper's Hildreth method (:class:`~lagmpc.qp.HildrethSolver`), warm-started from
    the previous step's multipliers."""


class OnFailure(enum.Enum):
    """What a controller applies when its primary solver does not report optimal."""

    ACTIVE_SET = "active-set"
    """Solve with the active-set method; hold the input if that fails too."""
    HOLD = "hold"
    """``Delta u = 0`` (``u(k) = u(k-1)``), always within the hard bounds."""
    CLIP = "clip"
    """The primary solver's last iterate, its first move projected onto the hard bounds."""
    RAISE = "raise"
    """Raise :class:`QPFailureError`."""


class Fallback(enum.Enum):
    """What the controller applied when the primary solver did not return an optimum."""

    NONE = "none"
    """The primary solver's optimum was applied."""
    ACTIVE_SET = "active-set"
    """The active-set method's optimum was applied."""
    HOLD = "hold"
    """``Delta u = 0`` (``u(k) = u(k-1)``)."""
    CLIP = "clip"
    """The primary solver's last iterate, its first move clipped to the hard bounds."""


def _as_enum(name: str, value: Any, cls: type[enum.Enum]) -> Any:
    if isinstance(value, cls):
        return value
    try:
        return cls(value)
    except ValueError:
        valid = ", ".join(repr(m.value) for m in cls)
        raise ValueError(f"Parameter {name} must be one of {valid}, got {value!r}") from None


@dataclass(frozen=True)
class SolverSettings:
    """QP solver settings of a controller.

    Parameters
    ----------
    method : Method or {"active-set", "hildreth"}
        Primary solver (default the exact active-set method).
    max_sweeps : int
        Hildreth's sweep cap per step (default 200).
    tol : float
        Hildreth's target accuracy of the decision vector (default 1e-8), ``> 0``.
    on_failure : OnFailure or {"active-set", "hold", "clip", "raise"}
        Policy when the primary solver does not report optimal (default ``"active-set"``).
        Every policy keeps the applied ``u`` and ``Delta u`` within their hard bounds.
    warm_start : bool
        Start from the previous step's multipliers / active rows (default true).

    Examples
    --------
    >>> SolverSettings(method="hildreth").method
    <Method.HILDRETH: 'hildreth'>
    """

    method: Method = Method.ACTIVE_SET
    max_sweeps: int = 200
    tol: float = 1e-8
    on_failure: OnFailure = OnFailure.ACTIVE_SET
    warm_start: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", _as_enum("method", self.method, Method))
        object.__setattr__(self, "on_failure",
                           _as_enum("on_failure", self.on_failure, OnFailure))
        object.__setattr__(self, "max_sweeps", as_int("max_sweeps", self.max_sweeps, minimum=1))
        object.__setattr__(self, "tol", as_positive_float("tol", self.tol))
        object.__setattr__(self, "warm_start", as_bool("warm_start", self.warm_start))

    @classmethod
    def from_dict(cls, options: dict[str, Any]) -> SolverSettings:
        """Build from a mapping, rejecting unknown keys by name."""
        reject_unknown("solver option", options, cls.__dataclass_fields__)
        return cls(**options)


@dataclass(eq=False)
class ControllerState:
    """The mutable memory of a controller between steps.

    Attributes
    ----------
    u_prev : ndarray, shape (n_u,)
        ``u(k-1)``, the last applied input.
    x_prev : ndarray, shape (n,), or None
        ``x_m(k-1)``; ``None`` until the first step (the plant is then taken to be at rest).
    multipliers : ndarray, shape (n_rows,)
        The last accepted solution's multipliers (the warm start of the next solve).
    """

    u_prev: FloatArray
    x_prev: FloatArray | None
    multipliers: FloatArray = field(repr=False)

    def copy(self) -> ControllerState:
        """An independent copy."""
        return ControllerState(self.u_prev.copy(),
                               None if self.x_prev is None else self.x_prev.copy(),
                               self.multipliers.copy())


class StepResult(NamedTuple):
    """What one control step computed (an immutable named tuple: cheap to build per step).

    Attributes
    ----------
    u : ndarray, shape (n_u,)
        Input to apply over the next sample (units of the model's inputs).
    du : ndarray, shape (n_u,)
        ``u - u(k-1)``.
    eta : ndarray, shape (n_eta,)
        Laguerre coefficients of the applied solution (zeros when the input was held).
    slack : ndarray, shape (n_slack,)
        Slacks of the soft state constraints (0 when met).
    status : QPStatus
        Status of the primary solver.
    fallback : Fallback
        Which fallback, if any, produced the applied input.
    iterations : int
        Primary solver's sweeps (Hildreth) or active-set changes; 0 when the unconstrained
        solution was feasible.
    n_active : int
        Active constraint rows at the applied solution (not counting the soft constraints'
        own ``s >= 0`` rows, which are active whenever a soft constraint is met).
    max_violation : float or None
        Largest constraint violation of the applied QP solution (units of the rows); ``None``
        where it was not computed (the compiled step).
    clip_correction : float
        Largest change made by the final projection of ``Delta u(k)`` onto the hard bounds
        (rounding-level when the solver converged).
    solve_time : float
        Wall time of the step in seconds.
    """

    u: FloatArray
    du: FloatArray
    eta: FloatArray
    slack: FloatArray
    status: QPStatus
    fallback: Fallback
    iterations: int
    n_active: int
    max_violation: float | None
    clip_correction: float
    solve_time: float

    @property
    def success(self) -> bool:
        """Whether the primary solver reported optimal."""
        return self.status is QPStatus.OPTIMAL


class DesignProperties:
    """The controller protocol's design properties of a step that wraps a designed
    :class:`~lagmpc.control.LaguerreMPC` (``self.mpc``) and its online QP (``self.qp``): the
    compiled, the generated-C and the processor-in-the-loop steps share them."""

    mpc: Any
    qp: Any

    @property
    def plant(self) -> Any:
        """The controller's plant model."""
        return self.mpc.plant

    @property
    def preview(self) -> bool:
        """Whether the controller takes the reference window ``r(k+1..k+Np)``."""
        return self.qp.preview

    @property
    def Np(self) -> int:
        """Prediction horizon."""
        return self.qp.Np

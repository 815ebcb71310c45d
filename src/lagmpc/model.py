"""Discrete LTI models, zero-order-hold discretisation and the velocity-form augmentation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .validation import FloatArray, as_float_array, as_positive_float

__all__ = ["AugmentedModel", "DiscreteModel", "as_discrete_model", "augment", "c2d_zoh"]


@dataclass(frozen=True, eq=False)
class DiscreteModel:
    """A discrete-time LTI plant ``x(k+1) = A x(k) + B u(k)``, ``y(k) = C x(k)``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    C : array_like, shape (q, n)
    dt : float
        Sampling period in seconds, ``> 0``.

    Raises
    ------
    ValueError
        If a matrix has the wrong shape or holds NaN/inf, the model has no state, input or
        output (``n``, ``m`` or ``q`` is 0), or ``dt <= 0``.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    dt: float

    def __post_init__(self) -> None:
        A, B = _state_matrices(self.A, self.B)
        n = A.shape[0]
        C = as_float_array("C", self.C, ndim=2)
        if C.shape[1] != n:
            raise ValueError(f"Parameter C has shape {C.shape} but should be (q, {n})")
        if C.shape[0] == 0:
            raise ValueError(f"Parameter C has shape {C.shape} but should be (q, {n}) with "
                             "q >= 1: a model needs at least one output")
        dt = as_positive_float("dt", self.dt)
        for name, val in (("A", A), ("B", B), ("C", C)):
            val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "dt", dt)

    @property
    def n_states(self) -> int:
        """Number of plant states ``n``."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``q``."""
        return self.C.shape[0]

    @classmethod
    def from_continuous(cls, A: Any, B: Any, C: Any, dt: float) -> DiscreteModel:
        """Zero-order-hold discretisation of ``dx/dt = A x + B u``, ``y = C x``.

        Examples
        --------
        >>> m = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
        >>> m.B.ravel()
        array([0.005, 0.1  ])
        """
        Ad, Bd = c2d_zoh(A, B, dt)
        return cls(Ad, Bd, C, dt)


def c2d_zoh(A: Any, B: Any, dt: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretisation via the block matrix exponential.

    Returns
    -------
    Ad : ndarray, shape (n, n)
        ``expm(A dt)``.
    Bd : ndarray, shape (n, m)
        ``integral_0^dt expm(A s) ds @ B``.
    """
    A, B = _state_matrices(A, B)
    dt = as_positive_float("dt", dt)
    n, m = B.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = A
    blk[:n, n:] = B
    E = scipy.linalg.expm(blk * dt)
    return E[:n, :n], E[:n, n:]


def _state_matrices(A: Any, B: Any) -> tuple[FloatArray, FloatArray]:
    """``A`` (n, n) and ``B`` (n, m) as float arrays, with ``n >= 1`` and ``m >= 1``.

    Raises
    ------
    ValueError
        For a wrong shape, NaN/inf, or a model without states or inputs.
    """
    A = as_float_array("A", A, ndim=2)
    n = A.shape[0]
    A = as_float_array("A", A, shape=(n, n))
    if n == 0:
        raise ValueError(f"Parameter A has shape {A.shape} but should be (n, n) with n >= 1: "
                         "a model needs at least one state")
    B = as_float_array("B", B, ndim=2)
    if B.shape[0] != n:
        raise ValueError(f"Parameter B has shape {B.shape} but should be ({n}, m)")
    if B.shape[1] == 0:
        raise ValueError(f"Parameter B has shape {B.shape} but should be ({n}, m) with m >= 1: "
                         "a model needs at least one input")
    return A, B


def as_discrete_model(obj: Any, dt: float | None = None) -> DiscreteModel:
    """Accept a :class:`DiscreteModel`, a ``scipy.signal`` or python-control state-space object.

    Continuous-time objects are discretised by zero-order hold with sampling period ``dt``.
    Discrete-time objects keep their own period (``dt``, if given, must agree).

    Raises
    ------
    TypeError
        If ``obj`` is not a recognised state-space model.
    ValueError
        If ``dt`` is missing for a continuous model or disagrees with a discrete one.
    """
    if isinstance(obj, DiscreteModel):
        if dt is not None and not np.isclose(dt, obj.dt):
            raise ValueError(f"Parameter dt = {dt} disagrees with the model's dt = {obj.dt}")
        return obj
    if not all(hasattr(obj, k) for k in ("A", "B", "C")):
        raise TypeError(
            "Parameter model must be a DiscreteModel or a state-space object with A, B, C "
            f"(scipy.signal.StateSpace, control.StateSpace); got {type(obj).__name__}"
        )
    model_dt = getattr(obj, "dt", None)
    # scipy.signal: dt is None for continuous; python-control: dt == 0 for continuous,
    # True for an unspecified discrete period.
    continuous = model_dt is None or (model_dt is not True and float(model_dt) == 0.0)
    if continuous:
        if dt is None:
            raise ValueError("Parameter dt is required to discretise a continuous-time model")
        return DiscreteModel.from_continuous(np.asarray(obj.A), np.asarray(obj.B),
                                             np.asarray(obj.C), dt)
    if model_dt is True:
        if dt is None:
            raise ValueError("Parameter dt is required: the discrete model has no sampling period")
        model_dt = dt
    period = float(model_dt)  # type: ignore[arg-type]
    if dt is not None and not np.isclose(dt, period):
        raise ValueError(f"Parameter dt = {dt} disagrees with the model's dt = {model_dt}")
    return DiscreteModel(np.asarray(obj.A), np.asarray(obj.B), np.asarray(obj.C), period)


@dataclass(frozen=True, eq=False)
class AugmentedModel:
    """The velocity-form model of seed paper eqs. 17-19.

    State ``x(k) = [Delta x_m(k); y(k)]`` (length ``n + q``), input ``Delta u(k)``::

        A = [[A_m, 0], [C_m A_m, I]],  B = [[B_m], [C_m B_m]],  C = [0, I]
    """

    plant: DiscreteModel
    A: FloatArray
    B: FloatArray
    C: FloatArray

    @property
    def n_states(self) -> int:
        """Augmented state dimension ``n + q``."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``q``."""
        return self.C.shape[0]


def augment(model: DiscreteModel) -> AugmentedModel:
    """Build the velocity-form (integrating) model of ``model``."""
    if not isinstance(model, DiscreteModel):
        raise TypeError(f"Parameter model must be a DiscreteModel, got {type(model).__name__}")
    n, q = model.n_states, model.n_outputs
    Am, Bm, Cm = model.A, model.B, model.C
    A = np.zeros((n + q, n + q))
    A[:n, :n] = Am
    A[n:, :n] = Cm @ Am
    A[n:, n:] = np.eye(q)
    B = np.vstack([Bm, Cm @ Bm])
    C = np.hstack([np.zeros((q, n)), np.eye(q)])
    for M in (A, B, C):
        M.setflags(write=False)
    return AugmentedModel(model, A, B, C)

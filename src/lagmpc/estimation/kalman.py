"""Kalman filters on a discrete LTI model, optionally with constant disturbance states.

Model (``k`` the sample index)::

    x(k+1) = A x(k) + B u(k) + w(k),   w ~ N(0, W)
    y(k)   = H x(k) + v(k),            v ~ N(0, V)

``H`` is the measurement matrix (default the model's ``C``). The filter is run as
``x_hat(k|k) = update(y(k), u(k-1))``: predict with the input applied over the last period,
then correct with the new measurement. The steady-state filter uses the a-priori covariance
``P`` of the discrete algebraic Riccati equation (``scipy.linalg.solve_discrete_are``),
``P = A P A^T - A P H^T (H P H^T + V)^-1 H P A^T + W``, the gain
``L = P H^T (H P H^T + V)^-1`` and the a-posteriori covariance ``P_post = (I - L H) P``.

Offset-free estimation (Wang 2009, ch. 2; Pannocchia & Rawlings 2003): constant input
disturbances ``d_i`` (``x(k+1) = A x + B (u + d_i)``) and output disturbances ``d_o``
(``y = H x + d_o``) are appended as random-walk states by :func:`with_disturbances`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.linalg

from ..model import DiscreteModel
from ..validation import FloatArray, as_float_array, check_psd

__all__ = ["KalmanFilter", "Observer", "steady_state_kalman", "with_disturbances"]


@runtime_checkable
class Observer(Protocol):
    """Anything that turns measurements and applied inputs into a state estimate."""

    def reset(self, x0: Any = None) -> None: ...

    def update(self, y: FloatArray, u: FloatArray) -> FloatArray:
        """``x_hat(k|k)`` from ``y(k)`` and the input ``u(k-1)`` applied since the last call."""
        ...


def steady_state_kalman(A: Any, H: Any, W: Any, V: Any
                        ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Steady-state filter gain and covariances.

    Parameters
    ----------
    A : array_like, shape (n, n)
    H : array_like, shape (p, n)
    W : array_like, shape (n, n)
        Process-noise covariance, PSD.
    V : array_like, shape (p, p)
        Measurement-noise covariance, positive definite.

    Returns
    -------
    L : ndarray, shape (n, p)
        Filter gain ``x(k|k) = x(k|k-1) + L (y - H x(k|k-1))``.
    P : ndarray, shape (n, n)
        A-priori error covariance (DARE solution).
    P_post : ndarray, shape (n, n)
        A-posteriori covariance ``(I - L H) P``.

    Raises
    ------
    ValueError
        If the DARE has no stabilising solution (``(A, H)`` not detectable or
        ``(A, W^1/2)`` with unit-circle uncontrollable modes).
    """
    A = as_float_array("A", A, ndim=2)
    n = A.shape[0]
    A = as_float_array("A", A, shape=(n, n))
    H = as_float_array("H", H, ndim=2)
    if H.shape[1] != n:
        raise ValueError(f"Parameter H has shape {H.shape} but should be (p, {n})")
    p = H.shape[0]
    W = as_float_array("W", W, shape=(n, n))
    V = as_float_array("V", V, shape=(p, p))
    check_psd("W", W, strict=False)
    check_psd("V", V, strict=True)
    try:
        P = scipy.linalg.solve_discrete_are(A.T, H.T, W, V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"The filter's DARE has no stabilising solution: {exc}") from exc
    P = 0.5 * (P + P.T)
    S = H @ P @ H.T + V
    L = scipy.linalg.solve(S, H @ P, assume_a="pos").T
    P_post = (np.eye(n) - L @ H) @ P
    return L, P, 0.5 * (P_post + P_post.T)


def with_disturbances(model: DiscreteModel, *, input_disturbances: Sequence[int] = (),
                      output_disturbances: Sequence[int] = (), H: Any = None,
                      disturbance_matrix: Any = None) -> tuple[DiscreteModel, FloatArray]:
    """Append constant (random-walk) disturbance states for offset-free estimation.

    Parameters
    ----------
    model : DiscreteModel
        ``n`` states, ``m`` inputs.
    input_disturbances : sequence of int
        Inputs ``i`` with a disturbance ``d_i`` added to them: ``x(k+1) = A x + B (u + E d)``.
    output_disturbances : sequence of int
        Measurement rows ``j`` with an additive constant ``d_o,j``.
    H : array_like, shape (p, n), optional
        Measurement matrix (default ``model.C``).
    disturbance_matrix : array_like, shape (n, n_e), optional
        Further constant disturbances ``d_e`` entering as ``x(k+1) = ... + E_x d_e`` (e.g.
        forces not aligned with any input).

    Returns
    -------
    model_d : DiscreteModel
        States ``[x; d_i; d_e; d_o]``, same inputs, ``C`` padded with zeros.
    H_d : ndarray, shape (p, n + n_di + n_do)
        The measurement matrix of the augmented state.
    """
    if not isinstance(model, DiscreteModel):
        raise TypeError(f"Parameter model must be a DiscreteModel, got {type(model).__name__}")
    n, m = model.n_states, model.n_inputs
    H = model.C if H is None else as_float_array("H", H, ndim=2)
    if H.shape[1] != n:
        raise ValueError(f"Parameter H has shape {H.shape} but should be (p, {n})")
    p = H.shape[0]
    di = [int(i) for i in input_disturbances]
    do = [int(j) for j in output_disturbances]
    if any(not 0 <= i < m for i in di) or len(set(di)) != len(di):
        raise ValueError(f"Parameter input_disturbances must be distinct inputs in 0..{m - 1}")
    if any(not 0 <= j < p for j in do) or len(set(do)) != len(do):
        raise ValueError(f"Parameter output_disturbances must be distinct rows in 0..{p - 1}")
    Ex = (np.zeros((n, 0)) if disturbance_matrix is None
          else as_float_array("disturbance_matrix", disturbance_matrix, ndim=2))
    if Ex.shape[0] != n:
        raise ValueError(
            f"Parameter disturbance_matrix has shape {Ex.shape} but should be ({n}, n_e)")
    ne = Ex.shape[1]
    N = n + len(di) + ne + len(do)
    A = np.eye(N)
    A[:n, :n] = model.A
    A[:n, n:n + len(di)] = model.B[:, di]
    A[:n, n + len(di):n + len(di) + ne] = Ex
    B = np.zeros((N, m))
    B[:n] = model.B
    Hd = np.zeros((p, N))
    Hd[:, :n] = H
    Hd[do, n + len(di) + ne + np.arange(len(do))] = 1.0
    C = np.zeros((model.n_outputs, N))
    C[:, :n] = model.C
    return DiscreteModel(A, B, C, model.dt), Hd


class KalmanFilter:
    """Kalman filter (steady-state or time-varying) on a :class:`~lagmpc.model.DiscreteModel`.

    Parameters
    ----------
    model : DiscreteModel
    W : array_like, shape (n, n)
        Process-noise covariance, PSD (units of the states squared).
    V : array_like, shape (p, p)
        Measurement-noise covariance, positive definite.
    H : array_like, shape (p, n), optional
        Measurement matrix (default ``model.C``).
    steady_state : bool
        True (default): constant gain from the DARE. False: the time-varying filter
        (Riccati recursion from ``P0``), whose gain converges to the steady-state one.
    x0 : array_like, shape (n,), optional
        Initial estimate ``x(0|-1)`` (default 0).
    P0 : array_like, shape (n, n), optional
        Initial a-priori covariance (time-varying filter; default the steady-state ``P``).

    Attributes
    ----------
    L, P, P_post : ndarray
        Steady-state gain and covariances (:func:`steady_state_kalman`).
    P_k : ndarray
        Current a-posteriori covariance of the time-varying filter (``P_post`` when steady).
    """

    def __init__(self, model: DiscreteModel, W: Any, V: Any, *, H: Any = None,
                 steady_state: bool = True, x0: Any = None, P0: Any = None) -> None:
        if not isinstance(model, DiscreteModel):
            raise TypeError(f"Parameter model must be a DiscreteModel, got {type(model).__name__}")
        if not isinstance(steady_state, bool):
            raise TypeError(f"Parameter steady_state must be a bool, got {steady_state!r}")
        self.model = model
        n = model.n_states
        self.H = model.C.copy() if H is None else as_float_array("H", H, ndim=2)
        if self.H.shape[1] != n:
            raise ValueError(f"Parameter H has shape {self.H.shape} but should be (p, {n})")
        self.W = as_float_array("W", W, shape=(n, n))
        self.V = as_float_array("V", V, shape=(self.H.shape[0], self.H.shape[0]))
        self.L, self.P, self.P_post = steady_state_kalman(model.A, self.H, self.W, self.V)
        self.steady_state = steady_state
        self._x0 = np.zeros(n) if x0 is None else as_float_array("x0", x0, shape=(n,)).copy()
        self._P0 = self.P.copy() if P0 is None else as_float_array("P0", P0, shape=(n, n))
        self.reset()

    @property
    def x0(self) -> FloatArray:
        """The initial estimate ``x(0|-1)`` of :meth:`reset`, shape (n,)."""
        return self._x0.copy()

    def reset(self, x0: Any = None) -> None:
        """Restart from ``x0`` (default the constructor's) and ``P0``."""
        n = self.model.n_states
        x = self._x0 if x0 is None else as_float_array("x0", x0, shape=(n,))
        self._x_prior = x.copy()
        self._P_prior = self._P0.copy()
        self._first = True
        self.x_hat = x.copy()
        self.P_k = self.P_post.copy() if self.steady_state else self._P0.copy()

    def update(self, y: Any, u: Any) -> FloatArray:
        """``x_hat(k|k)`` from ``y(k)`` (shape (p,)) and ``u(k-1)`` (shape (m,)).

        At the first call after :meth:`reset` the prior is ``x0`` itself and ``u`` is
        ignored (no period has elapsed).
        """
        A, B = self.model.A, self.model.B
        y = as_float_array("y", y, shape=(self.H.shape[0],))
        u = as_float_array("u", u, shape=(self.model.n_inputs,))
        P_pr: FloatArray | None
        if self._first:
            x_pr, P_pr = self._x_prior, self._P_prior
            self._first = False
        else:
            x_pr = A @ self.x_hat + B @ u
            P_pr = None if self.steady_state else A @ self.P_k @ A.T + self.W
        if self.steady_state:
            L = self.L
        else:
            assert P_pr is not None  # the time-varying filter propagates its covariance
            S = self.H @ P_pr @ self.H.T + self.V
            L = scipy.linalg.solve(S, self.H @ P_pr, assume_a="pos").T
            I_LH = np.eye(A.shape[0]) - L @ self.H
            # Joseph form keeps P symmetric positive semi-definite
            self.P_k = I_LH @ P_pr @ I_LH.T + L @ self.V @ L.T
        self.x_hat = x_pr + L @ (y - self.H @ x_pr)
        return self.x_hat.copy()

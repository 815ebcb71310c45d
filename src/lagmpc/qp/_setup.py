"""Factorisations shared by the dense QP solvers, built once per constraint matrix."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .._validation import FloatArray, as_float_array, check_psd


class DenseQPData:
    """Precomputed data for ``min 1/2 x^T E x + F^T x  s.t.  M x <= gamma``.

    Rows of ``M`` are rescaled so that ``H = M E^-1 M^T`` has a unit diagonal; in these units
    a row's slack ``gamma_i - m_i x`` is the E-norm distance of ``x`` to the row's boundary.

    Parameters
    ----------
    E : array_like, shape (n, n)
        Symmetric positive definite Hessian.
    M : array_like, shape (n_rows, n)
        Constraint matrix; all-zero rows are rejected.
    """

    def __init__(self, E: FloatArray, M: FloatArray) -> None:
        E = as_float_array("E", E, ndim=2)
        n = E.shape[0]
        E = as_float_array("E", E, shape=(n, n))
        check_psd("E", E, strict=True)
        M = as_float_array("M", M, ndim=2)
        if M.shape[1] != n and not (M.size == 0):
            raise ValueError(f"Parameter M has shape {M.shape} but should be (n_rows, {n})")
        M = M.reshape(-1, n)
        self.n = n
        self.n_rows = M.shape[0]
        self.E = E
        self.R = scipy.linalg.cholesky(E, lower=False)  # E = R^T R
        self.R_inv = scipy.linalg.solve_triangular(self.R, np.eye(n), lower=False)
        self.E_inv = self.R_inv @ self.R_inv.T
        self.lam_min_E = float(np.linalg.eigvalsh(E)[0])
        self.M = M
        if self.n_rows:
            MRi = M @ self.R_inv
            norms = np.linalg.norm(MRi, axis=1)
            if (norms <= 1e-300).any():
                i = int(np.argmin(norms))
                raise ValueError(f"Parameter M has an all-zero row {i}")
            self.d = 1.0 / norms  # row scaling
        else:
            self.d = np.zeros(0)
            MRi = np.zeros((0, n))
        self.Ms = M * self.d[:, None]  # scaled rows
        self.G = MRi * self.d[:, None]  # scaled rows in the z = R x metric (unit norm)
        self.Ps = self.E_inv @ self.Ms.T  # (n, n_rows): x(lam) = x0 - Ps @ lam_s
        self.Hs = self.Ms @ self.Ps  # unit diagonal
        self.Hs = (self.Hs + self.Hs.T) / 2
        np.fill_diagonal(self.Hs, 1.0)

    def check_rhs(self, F: FloatArray, gamma: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Validate ``F`` (n,) and ``gamma`` (n_rows,)."""
        F = np.asarray(F, dtype=float)
        gamma = np.asarray(gamma, dtype=float)
        if F.shape != (self.n,):
            raise ValueError(f"Parameter F has shape {F.shape} but should be ({self.n},)")
        if gamma.shape != (self.n_rows,):
            raise ValueError(
                f"Parameter gamma has shape {gamma.shape} but should be ({self.n_rows},)")
        if not np.isfinite(F).all():
            raise ValueError("Parameter F contains NaN or inf")
        if np.isnan(gamma).any():
            raise ValueError("Parameter gamma contains NaN")
        return F, gamma

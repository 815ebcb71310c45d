"""Loop-level kernels of Hildreth's method for the compiled controller.

Written with scalar loops so that ``numba.njit`` compiles them to allocation-free code; the
same functions serve :class:`~lagmpc.qp.HildrethSolver` (the reference path) and the
compiled step, and run as plain Python without numba.

All data are in scaled units: rows of ``M`` scaled so that ``Hs = M E^-1 M^T`` has a unit
diagonal; ``s = K + Hs lam`` is then the E-norm distance of ``x(lam)`` to each row's boundary.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit, njit_inner
from .spec import DOUBLE

EPS64 = DOUBLE.eps64


@njit_inner
def kkt_ok(K: np.ndarray, lam: np.ndarray, s: np.ndarray, tol_E: float,
           h_sum: float) -> bool:
    """The convergence test shared by the sweeps and the active-set finish.

    With ``floor`` the rounding level of ``s``: ``floor <= tol_E``, ``max(0, -s - floor) <=
    tol_E`` and ``sum(lam (|s| - floor)+) + max(lam) sum((-s - floor)+) <= tol_E^2``; the last
    sum estimates ``||x - x*||_E^2``. ``h_sum`` is the largest absolute row sum of ``Hs``.
    """
    n = s.shape[0]
    lam_max = 0.0
    k_max = 0.0
    for i in range(n):
        if lam[i] > lam_max:
            lam_max = lam[i]
        a = abs(K[i])
        if a > k_max:
            k_max = a
    floor = EPS64 * (k_max + lam_max * h_sum)
    if floor > tol_E:
        return False
    viol = 0.0
    sum_viol = 0.0
    comp = 0.0
    for i in range(n):
        si = s[i]
        if si < -floor:
            v = -si - floor
            sum_viol += v
            if v > viol:
                viol = v
        a = abs(si) - floor
        if a > 0.0:
            comp += lam[i] * a
    return viol <= tol_E and comp + lam_max * sum_viol <= tol_E * tol_E


@njit
def hildreth_sweeps(Hs: np.ndarray, K: np.ndarray, s: np.ndarray, lam: np.ndarray,
                    max_sweeps: int, tol_E: float, h_sum: float) -> tuple[int, int]:
    """Hildreth sweeps (eqs. 35-36) in place until :func:`kkt_ok` or ``max_sweeps``.

    ``s`` must equal ``K + Hs @ lam`` on entry; both are updated in place.
    Returns ``(code, sweeps)`` with ``code`` 0 = converged, 1 = sweep cap.
    """
    n = s.shape[0]
    for sweep in range(1, max_sweeps + 1):
        for i in range(n):
            new = lam[i] - s[i]  # h_ii = 1
            if new < 0.0:
                new = 0.0
            delta = new - lam[i]
            if delta != 0.0:
                lam[i] = new
                for j in range(n):
                    s[j] += Hs[i, j] * delta  # Hs is symmetric: row i is column i
        if kkt_ok(K, lam, s, tol_E, h_sum):
            return 0, sweep
    return 1, max_sweeps

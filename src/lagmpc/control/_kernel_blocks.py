"""The building blocks of the compiled step (:mod:`lagmpc.control._kernel`): views of the
flat buffers and the loops that mirror :class:`~lagmpc.control.online.OnlineQP`'s parts.

Scalar loops over small dense arrays, compiled by numba without allocation (plain Python
without numba); the buffer layout is :mod:`lagmpc.control.step_spec`'s.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit_fast_inner
from .step_spec import F_BASE, I_BASE

__all__ = ["feedback_state", "fview", "iview", "rhs", "seg", "slacks", "unconstrained"]


@njit_fast_inner
def fview(fb: np.ndarray, ib: np.ndarray, slot: int) -> np.ndarray:
    """The float array in ``slot`` (flat)."""
    return fb[ib[F_BASE + slot]:ib[F_BASE + slot + 1]]


@njit_fast_inner
def iview(ib: np.ndarray, slot: int) -> np.ndarray:
    """The integer array in ``slot``."""
    return ib[ib[I_BASE + slot]:ib[I_BASE + slot + 1]]


@njit_fast_inner
def seg(buf: np.ndarray, ib: np.ndarray, at: int) -> np.ndarray:
    """The segment of ``buf`` whose offset is ``ib[at]`` (``at`` = a segment table's base
    plus the slot, e.g. ``S_BASE + StateSlot.LAM``; one compiled copy per buffer type)."""
    return buf[ib[at]:ib[at + 1]]


@njit_fast_inner
def feedback_state(x: np.ndarray, xprev: np.ndarray, has_prev: bool, r: np.ndarray,
                   C: np.ndarray, preview: bool, xa: np.ndarray) -> None:
    """``xa = [x - x_prev; C x - r]`` (``[x - x_prev; C x]`` in preview mode)."""
    q, n = C.shape
    for i in range(n):
        xa[i] = x[i] - xprev[i] if has_prev else 0.0
    for i in range(q):
        y = 0.0
        for j in range(n):
            y += C[i, j] * x[j]
        xa[n + i] = y if preview else y - r[i]


@njit_fast_inner
def unconstrained(xa: np.ndarray, r: np.ndarray, Kx: np.ndarray, Kr: np.ndarray,
                  z0s: np.ndarray, preview: bool, z0: np.ndarray) -> None:
    """``z0 = [-Kx xa + Kr r; z0s]``, the unconstrained minimiser."""
    n_eta, n_x = Kx.shape
    for i in range(n_eta):
        v = 0.0
        for j in range(n_x):
            v -= Kx[i, j] * xa[j]
        if preview:
            for j in range(Kr.shape[1]):
                v += Kr[i, j] * r[j]
        z0[i] = v
    for i in range(z0s.shape[0]):
        z0[n_eta + i] = z0s[i]


@njit_fast_inner
def rhs(x: np.ndarray, uprev: np.ndarray, xprev: np.ndarray, has_prev: bool,
        td: np.ndarray, tdi: np.ndarray, tdp: np.ndarray, order: np.ndarray,
        starts: np.ndarray, p: np.ndarray, gt: np.ndarray) -> None:
    """Scaled right-hand sides ``gt = min over merged rows of (T p)`` (CSR map)."""
    m, n = uprev.shape[0], x.shape[0]
    p[0] = 1.0
    for i in range(m):
        p[1 + i] = uprev[i]
    for i in range(n):
        p[1 + m + i] = x[i]
        p[1 + m + n + i] = x[i] - xprev[i] if has_prev else 0.0
    n_rows, n_raw = gt.shape[0], order.shape[0]
    for g in range(n_rows):
        end = starts[g + 1] if g + 1 < n_rows else n_raw
        best = np.inf
        for t in range(starts[g], end):
            row = order[t]
            v = 0.0
            for t2 in range(tdp[row], tdp[row + 1]):
                v += td[t2] * p[tdi[t2]]
            if v < best:
                best = v
        gt[g] = best


@njit_fast_inner
def slacks(gt: np.ndarray, z0: np.ndarray, xa: np.ndarray, Ms: np.ndarray, MK: np.ndarray,
           CZ: np.ndarray, preview: bool, K: np.ndarray) -> float:
    """Scaled slacks ``K = gt - Ms z0`` of the unconstrained point; returns ``min(K)``, or NaN
    as soon as a slack is NaN."""
    n_rows, n_z = Ms.shape
    smin = np.inf
    for g in range(n_rows):
        v = gt[g]
        if preview:
            for j in range(n_z):
                v -= Ms[g, j] * z0[j]
        else:  # Ms z0 = -(Ms Kx) xa + Ms_s z0s, folded offline
            for j in range(MK.shape[1]):
                v += MK[g, j] * xa[j]
            v -= CZ[g]
        K[g] = v
        if v != v:  # NaN (an overflow upstream): min() would drop it
            return np.nan
        if v < smin:
            smin = v
    return smin

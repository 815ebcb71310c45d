"""Workspace and ``L D L^T`` factor of the dual active-set method's working set.

The working set ``W`` of :mod:`lagmpc.qp._daset` lives in a :class:`DASetWorkspace`, with
the factorisation ``Hs[W, W] = L D L^T`` updated by one row/column at a time: a forward
solve to add a row (:func:`_add`), Gill-Golub-Murray-Saunders method C1 to remove one
(:func:`_remove`), and the triangular solves on the working set (:func:`_solve_star`,
:func:`_solve_y`, :func:`_singular_direction`). Every operation costs ``O(|W|^2)``,
independent of the number of variables.

Warm start with factor reuse. ``Hs`` is constant, so the factor of a working set stays valid
from one control step to the next while only ``w`` and ``g`` change: the workspace keeps
``W``, ``L``, ``D`` and ``lam_W`` of the previous solution, and the next solve starts from
them. :func:`daset_set_working` builds the factor for an arbitrary set instead
(``O(|W|^3)``), :func:`daset_reset` empties it. The factor is rebuilt from ``Hs`` after
:data:`~lagmpc.qp.spec.REFACTOR_EVERY` updates so that rounding cannot accumulate.

Porting notes (for a C version). State = two flat buffers (:func:`workspace_sizes`,
:func:`workspace_views`): floats ``L[(n+1)^2] D[n+1] lam[n+1] lam_star[n+1] y[n+1] s[m]``,
ints ``W[n+1] in_W[m] iv[4] rows[n+1]`` with ``iv = {nW, singular index or -1, updates since the
last refactorisation, adds in the last solve}``; an all-zero buffer is an empty set. ``L``
is dense row-major, row ``i`` holding ``L[i][0..i-1]`` (unit diagonal implicit).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import njit_fast_inner
from .spec import DOUBLE

__all__ = [
    "P_TOL",
    "SING_TOL",
    "DASetWorkspace",
    "daset_reset",
    "daset_set_working",
    "make_workspace",
    "workspace_sizes",
    "workspace_views",
]

SING_TOL = DOUBLE.da_sing
"""A new pivot below this counts as linear dependence (``Tolerances.da_sing``)."""
P_TOL = DOUBLE.da_p
"""Null-vector entries above ``-P_TOL`` do not block (``Tolerances.da_p``)."""

# integer state slots (ws.iv)
_NW, _SING, _NUPD, _NADD = 0, 1, 2, 3


class DASetWorkspace(NamedTuple):
    """Preallocated state of :func:`daset_solve` for ``n`` variables and ``m`` rows.

    The working set lives here between calls (warm start with factor reuse). Create it with
    :func:`make_workspace`.

    Attributes
    ----------
    W : ndarray of int64, shape (n + 1,)
        Working rows ``W[:nW]`` (one extra slot for a dependent row being added).
    in_W : ndarray of int64, shape (m,)
        1 for rows in the working set.
    L : ndarray, shape (n + 1, n + 1)
        Unit lower-triangular factor; row ``i`` holds ``L[i, :i]``.
    D : ndarray, shape (n + 1,)
        Pivots of ``Hs[W, W] = L diag(D) L^T``.
    lam : ndarray, shape (n + 1,)
        Dual iterate on the working set (the multipliers of the last solution).
    lam_star : ndarray, shape (n + 1,)
        Minimiser of the dual on the working set, or the singular direction.
    y : ndarray, shape (n + 1,)
        Scratch (triangular solves, removal update).
    s : ndarray, shape (m,)
        Slacks ``g - G xi`` of the last dual-feasible point.
    iv : ndarray of int64, shape (4,)
        ``[nW, singular index (-1: none), updates since the last refactorisation, adds]``.
    rows : ndarray of int64, shape (n + 1,)
        Scratch (the fallback's active rows).
    """

    W: np.ndarray
    in_W: np.ndarray
    L: np.ndarray
    D: np.ndarray
    lam: np.ndarray
    lam_star: np.ndarray
    y: np.ndarray
    s: np.ndarray
    iv: np.ndarray
    rows: np.ndarray


def workspace_sizes(n: int, m: int) -> tuple[int, int]:
    """Lengths ``(n_float, n_int)`` of the two flat buffers behind a workspace."""
    k = n + 1
    return k * k + 4 * k + m, 2 * k + m + 4


@njit_fast_inner
def workspace_views(fbuf: np.ndarray, ibuf: np.ndarray, n: int, m: int) -> DASetWorkspace:
    """A :class:`DASetWorkspace` of views into a float buffer and an int64 buffer of the
    lengths given by :func:`workspace_sizes` (for a compiled caller that keeps its state in
    flat buffers: building the views costs nothing, unlike passing a tuple of nine arrays
    from Python). All-zero buffers are an empty workspace."""
    k = n + 1
    L = fbuf[0:k * k].reshape((k, k))
    o = k * k
    D = fbuf[o:o + k]
    lam = fbuf[o + k:o + 2 * k]
    lam_star = fbuf[o + 2 * k:o + 3 * k]
    y = fbuf[o + 3 * k:o + 4 * k]
    s = fbuf[o + 4 * k:o + 4 * k + m]
    W = ibuf[0:k]
    in_W = ibuf[k:k + m]
    iv = ibuf[k + m:k + m + 4]
    rows = ibuf[k + m + 4:2 * k + m + 4]
    return DASetWorkspace(W, in_W, L, D, lam, lam_star, y, s, iv, rows)


def make_workspace(n: int, m: int) -> DASetWorkspace:
    """Allocate an empty workspace for ``n`` variables and ``m`` constraint rows."""
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"Parameter n must be a positive integer, got {n!r}")
    if not (isinstance(m, int | np.integer) and m >= 0):
        raise ValueError(f"Parameter m must be a non-negative integer, got {m!r}")
    nf, ni = workspace_sizes(int(n), int(m))
    ws = workspace_views(np.zeros(nf), np.zeros(ni, dtype=np.int64), int(n), int(m))
    daset_reset(ws)
    return ws


@njit_fast_inner
def daset_reset(ws: DASetWorkspace) -> None:
    """Empty the working set (the next solve starts cold, from ``lam = 0``)."""
    for j in range(ws.iv[_NW]):
        ws.in_W[ws.W[j]] = 0
        ws.W[j] = -1
        ws.lam[j] = 0.0
    ws.iv[_NW] = 0
    ws.iv[_SING] = -1
    ws.iv[_NUPD] = 0


@njit_fast_inner
def _add(ws: DASetWorkspace, Hs: np.ndarray, row: int, lam0: float) -> None:
    """Append ``row`` to the working set: new row of ``L`` by a forward solve, new pivot."""
    k = ws.iv[_NW]
    L = ws.L
    D = ws.D
    W = ws.W
    h = Hs[row]
    for i in range(k):
        v = h[W[i]]
        for j in range(i):
            v -= L[i, j] * L[k, j]
        L[k, i] = v
    d = h[row]
    for i in range(k):
        yi = L[k, i]
        li = yi / D[i]
        L[k, i] = li
        d -= yi * li
    n_max = W.shape[0] - 1
    W[k] = row
    ws.lam[k] = lam0
    ws.in_W[row] = 1
    ws.iv[_NW] = k + 1
    ws.iv[_NUPD] += 1
    if d < SING_TOL or k >= n_max:
        ws.iv[_SING] = k
        D[k] = 0.0
    else:
        D[k] = d


@njit_fast_inner
def _remove(ws: DASetWorkspace, r: int) -> None:
    """Remove working row ``r``: delete row/column ``r`` of ``L`` and apply the rank-one
    update ``L2 D2 L2^T + D_r l l^T`` of the trailing block (Gill et al. 1974, method C1)."""
    k = ws.iv[_NW]
    L = ws.L
    D = ws.D
    W = ws.W
    lam = ws.lam
    wv = ws.y
    ws.in_W[W[r]] = 0
    nu = k - r - 1
    for j in range(nu):
        wv[j] = L[r + 1 + j, r]
    for i in range(r + 1, k):  # old row i -> new row i - 1, dropping column r
        for j in range(r):
            L[i - 1, j] = L[i, j]
        for j in range(r + 1, i):
            L[i - 1, j - 1] = L[i, j]
    alpha = D[r]
    for j in range(nu):
        i = r + 1 + j  # old index of the trailing row
        pj = wv[j]
        di = D[i]
        dbar = di + alpha * pj * pj
        D[i - 1] = dbar
        if dbar > 0.0:
            beta = pj * alpha / dbar
            alpha = di * alpha / dbar
        else:  # both pivots zero: nothing to carry
            beta = 0.0
            alpha = 0.0
        for rr in range(j + 1, nu):
            wv[rr] -= pj * L[r + rr, r + j]
            L[r + rr, r + j] += beta * wv[rr]
    for i in range(r, k - 1):
        W[i] = W[i + 1]
        lam[i] = lam[i + 1]
    W[k - 1] = -1
    lam[k - 1] = 0.0
    D[k - 1] = 0.0
    k -= 1
    ws.iv[_NW] = k
    ws.iv[_NUPD] += 1
    s = ws.iv[_SING]
    if s == r:
        ws.iv[_SING] = -1
    elif s > r:
        ws.iv[_SING] = s - 1
    if ws.iv[_SING] < 0 and k > 0 and D[k - 1] < SING_TOL:
        ws.iv[_SING] = k - 1
        D[k - 1] = 0.0


@njit_fast_inner
def _drop_singular(ws: DASetWorkspace) -> None:
    """Drop a pending dependent row (always the last) so the workspace holds a valid factor."""
    s = ws.iv[_SING]
    if s < 0:
        return
    _remove(ws, s)
    ws.iv[_SING] = -1


@njit_fast_inner
def _refactor(ws: DASetWorkspace, Hs: np.ndarray) -> None:
    """Rebuild ``L D L^T`` of the working set from ``Hs`` (rows that are now dependent are
    dropped)."""
    k = ws.iv[_NW]
    rows = ws.W  # re-add in order; _add writes slot j only after reading slots < j
    lam = ws.lam
    ws.iv[_NW] = 0
    ws.iv[_SING] = -1
    kept = 0
    for j in range(k):
        row = rows[j]
        lj = lam[j]
        ws.in_W[row] = 0
        _add(ws, Hs, row, lj)
        if ws.iv[_SING] >= 0:
            ws.iv[_SING] = -1
            ws.iv[_NW] -= 1
            ws.in_W[row] = 0
        else:
            kept += 1
    for j in range(kept, k):
        rows[j] = -1
        lam[j] = 0.0
    ws.iv[_NUPD] = 0


@njit_fast_inner
def daset_set_working(ws: DASetWorkspace, Hs: np.ndarray, rows: np.ndarray, n_rows: int,
                      lam0: np.ndarray) -> int:
    """Make ``rows[:n_rows]`` (in order) the working set, factorising ``Hs[W, W]``.

    Rows already taken, rows that would make the set dependent (pivot below
    :data:`SING_TOL`) and rows beyond ``n`` are skipped. ``lam0[j]`` (clamped at 0) is the
    starting multiplier of ``rows[j]``. Cost ``O(|W|^3)``. Returns the size of the set.
    """
    daset_reset(ws)
    n_max = ws.W.shape[0] - 1
    for j in range(n_rows):
        row = rows[j]
        if ws.in_W[row] == 1 or ws.iv[_NW] >= n_max:
            continue
        lj = lam0[j] if lam0[j] > 0.0 else 0.0
        _add(ws, Hs, row, lj)
        if ws.iv[_SING] >= 0:
            k = ws.iv[_NW] - 1
            ws.in_W[row] = 0
            ws.W[k] = -1
            ws.lam[k] = 0.0
            ws.iv[_NW] = k
            ws.iv[_SING] = -1
    ws.iv[_NUPD] = 0
    return ws.iv[_NW]


@njit_fast_inner
def _solve_star(ws: DASetWorkspace, s0: np.ndarray) -> None:
    """``lam_star = -(L D L^T)^-1 s0[W]``: the minimiser of the dual on the working set."""
    k = ws.iv[_NW]
    L = ws.L
    y = ws.y
    W = ws.W
    ls = ws.lam_star
    for i in range(k):
        v = -s0[W[i]]
        for j in range(i):
            v -= L[i, j] * y[j]
        y[i] = v
    for i in range(k):
        y[i] /= ws.D[i]
    for i in range(k - 1, -1, -1):
        v = y[i]
        for j in range(i + 1, k):
            v -= L[j, i] * ls[j]
        ls[i] = v


@njit_fast_inner
def _singular_direction(ws: DASetWorkspace) -> None:
    """``lam_star = p``: null vector of ``Hs[W, W]`` with ``p = 1`` at the dependent (last)
    row, ``p[:k] = -L[:k,:k]^-T l`` where ``l`` is the dependent row's part of ``L``."""
    k = ws.iv[_SING]
    L = ws.L
    p = ws.lam_star
    p[k] = 1.0
    for i in range(k - 1, -1, -1):
        v = -L[k, i]
        for j in range(i + 1, k):
            v -= L[j, i] * p[j]
        p[i] = v


@njit_fast_inner
def _solve_y(ws: DASetWorkspace) -> None:
    """``lam_star = (L D L^T)^-1 y`` for the residual ``y`` of the working rows."""
    k = ws.iv[_NW]
    L = ws.L
    y = ws.y
    d = ws.lam_star
    for i in range(k):
        v = y[i]
        for j in range(i):
            v -= L[i, j] * y[j]
        y[i] = v
    for i in range(k):
        y[i] /= ws.D[i]
    for i in range(k - 1, -1, -1):
        v = y[i]
        for j in range(i + 1, k):
            v -= L[j, i] * d[j]
        d[i] = v

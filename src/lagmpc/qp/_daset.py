"""Warm-started dual active-set method with recursive LDL' updates (numba-compatible).

Solves the whitened QP of :mod:`lagmpc.qp._gi`,

    min 1/2 ||xi||^2 + w^T xi   s.t.   G xi <= g          (G: unit rows, Hs = G G^T),

through its dual in the multipliers alone,

    min_{lam >= 0}  1/2 lam^T Hs lam + s0^T lam,          s0 = g + G w,

whose gradient ``s = s0 + Hs lam`` is the vector of primal slacks ``g - G xi`` of
``xi = -w - G^T lam``. The method is that of DAQP (Arnstrom, Bemporad and Axehill, "A dual
active-set solver for embedded quadratic programming using recursive LDL' updates", IEEE
TAC 67(8), 2022): a working set ``W`` of rows, the factorisation ``Hs[W, W] = L D L^T``
updated by one row/column at a time (a forward solve to add, Gill-Golub-Murray-Saunders
method C1 to remove), and a dual iterate ``lam_W >= 0`` that moves towards the minimiser
``lam*`` of the dual on ``W``:

* ``lam*`` has a negative entry: step from ``lam`` towards ``lam*`` until the first entry
  reaches zero and remove that row (the dual objective decreases along the segment);
* ``lam* >= 0``: take it; if some row outside ``W`` has slack ``s_i < -tol`` add the most
  violated one (with ``lam_i = 0``), else ``lam*`` is optimal;
* the added row is (numerically) dependent on ``W`` (new pivot ``D < sing_tol``): move along
  the null vector ``p`` of ``Hs[W+i, W+i]`` (``G_W^T p = 0``, ``p_i = 1``) until a
  multiplier reaches zero and remove it -- Goldfarb and Idnani's pure dual step. If no entry
  of ``p`` is negative, ``p >= 0`` with ``G^T p = 0`` and ``s0^T p < 0`` is a Farkas
  certificate: the QP is infeasible.

Every operation on the working set costs ``O(|W|^2)``, independent of ``n``; the slack check
of a dual-feasible point costs ``O(m |W|)`` and the primal point ``O(n |W|)`` at the end.

Warm start with factor reuse. ``Hs`` is constant, so the factor of a working set stays valid
from one control step to the next while only ``w`` and ``g`` change: the workspace keeps
``W``, ``L``, ``D`` and ``lam_W`` of the previous solution, and the next solve starts from
them -- it checks dual feasibility (``lam*`` of the new right-hand side, dropping rows whose
multiplier would turn negative) and primal feasibility (adding violated rows) with no
refactorisation. :func:`daset_set_working` builds the factor for an arbitrary set instead
(``O(|W|^3)``), :func:`daset_reset` empties it. The factor is rebuilt from ``Hs`` after
:data:`REFACTOR_EVERY` updates so that rounding cannot accumulate over a long run.

Accuracy. The Gram matrix ``Hs[W, W]`` squares the conditioning of the active rows, which
the primal QR of :mod:`lagmpc.qp._gi` avoids. :func:`daset_solve` therefore certifies its
answer in the primal: it forms ``xi`` and the residual ``G_W xi - g_W`` of the active rows
directly from ``G``; above ``tol`` it applies one step of iterative refinement (as DAQP
does for near-singular factors) and, if the residual is still above ``tol`` or a multiplier
turned negative, returns :data:`DASET_NUMERICAL`. Together with :data:`DASET_MAX_ITER`
(cycling guard) and :data:`DASET_INFEASIBLE` this tells the caller to fall back to the
restart solver ``gi_solve``, which is exact on nearly dependent active sets.

All arrays are preallocated in a :class:`DASetWorkspace`; the kernels allocate nothing and
every loop is bounded by ``max_iter`` or the array sizes (plain loops, portable to C).

Porting notes (for a C version). State = two flat buffers (:func:`workspace_sizes`,
:func:`workspace_views`): floats ``L[(n+1)^2] D[n+1] lam[n+1] lam_star[n+1] y[n+1] s[m]``,
ints ``W[n+1] in_W[m] iv[4] rows[n+1]`` with ``iv = {nW, singular index or -1, updates since the
last refactorisation, adds in the last solve}``; an all-zero buffer is an empty set. ``L``
is dense row-major, row ``i`` holding ``L[i][0..i-1]`` (unit diagonal implicit). Every pass
of the main loop either changes the working set (counted against ``max_iter``) or returns,
so a solve costs at most ``(max_iter + 1)`` passes of ``O(m |W| + |W|^2)`` plus
``O(n |W|)`` for the primal point and its certificate (``O(m n)`` when the slacks are
recomputed from ``G``). Constants: :data:`SING_TOL`, :data:`P_TOL`, :data:`PIVOT_TOL`,
:data:`REFACTOR_EVERY`, :data:`CYCLE_TOL`; codes: ``DASET_*`` (0, 2, 3 as ``gi_solve``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._compile import njit_fast
from .._validation import FloatArray, as_float_array, as_int
from ._gi import GI_INFEASIBLE, GI_MAX_ITER, GI_OPTIMAL, gi_solve, gi_workspace
from .result import QPStatus

__all__ = [
    "DASET_INFEASIBLE",
    "DASET_MAX_ITER",
    "DASET_NUMERICAL",
    "DASET_OPTIMAL",
    "REFACTOR_EVERY",
    "DASetWorkspace",
    "WarmDualActiveSet",
    "WhitenedResult",
    "daset_exact_solve",
    "daset_reset",
    "daset_set_working",
    "daset_slacks",
    "daset_solve",
    "daset_solve_dual",
    "daset_solve_z",
    "make_workspace",
    "workspace_sizes",
    "workspace_views",
]

DASET_OPTIMAL = GI_OPTIMAL  # 0
DASET_INFEASIBLE = GI_INFEASIBLE  # 2: Farkas certificate found (dual unbounded)
DASET_MAX_ITER = GI_MAX_ITER  # 3: iteration cap (cycling guard)
DASET_NUMERICAL = 4  # the primal certificate failed, or NaN / -inf data: use the fallback

SING_TOL = 1e-11
"""A new pivot ``D`` below this (the squared sine of the angle between the added unit row and
the span of the working rows) counts as linear dependence. DAQP's default is 3.7e-11; the
rounding error of ``D = 1 - l^T D l`` is ``O(1e-16 cond(Hs_WW))``."""

P_TOL = 1e-12
"""Entries of the (dimensionless) singular direction above ``-P_TOL`` do not block."""

PIVOT_TOL = 1e-3
"""Below this smallest pivot of the final factor (nearly dependent active rows: the slacks
computed through ``Hs`` lose accuracy in proportion to the multipliers) the solution's
slacks are recomputed from ``G`` before it is accepted."""

REFACTOR_EVERY = 200
"""Factor updates after which the next solve rebuilds ``L D L^T`` of the working set."""

CYCLE_TOL = 10
"""Dual-feasible points without progress of the dual objective before Bland's rule (add the
lowest-indexed violated row) replaces the most-violated rule."""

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


@njit_fast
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


@njit_fast
def daset_reset(ws: DASetWorkspace) -> None:
    """Empty the working set (the next solve starts cold, from ``lam = 0``)."""
    for j in range(ws.iv[_NW]):
        ws.in_W[ws.W[j]] = 0
        ws.W[j] = -1
        ws.lam[j] = 0.0
    ws.iv[_NW] = 0
    ws.iv[_SING] = -1
    ws.iv[_NUPD] = 0


@njit_fast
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


@njit_fast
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


@njit_fast
def _drop_singular(ws: DASetWorkspace) -> None:
    """Drop a pending dependent row (always the last) so the workspace holds a valid factor."""
    s = ws.iv[_SING]
    if s < 0:
        return
    _remove(ws, s)
    ws.iv[_SING] = -1


@njit_fast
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


@njit_fast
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


@njit_fast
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


@njit_fast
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


@njit_fast
def daset_solve_dual(Hs: np.ndarray, s0: np.ndarray, ws: DASetWorkspace, tol: float,
                     max_iter: int) -> tuple[int, int]:
    """Dual active-set iterations from the working set held in ``ws``.

    Parameters
    ----------
    Hs : ndarray, shape (m, m)
        ``G G^T`` (unit diagonal, symmetric positive semidefinite).
    s0 : ndarray, shape (m,)
        Slacks ``g + G w`` of the unconstrained minimiser ``xi = -w``; ``+inf`` for rows
        without a bound (never added; dropped from the working set on entry).
    ws : DASetWorkspace
        Working set, factor and multipliers on entry (warm start); the solution's on exit.
    tol : float
        Primal tolerance: a row is violated when its slack is below ``-tol``; a multiplier
        counts as negative below ``-tol`` (multipliers have the units of the slacks).
    max_iter : int
        Cap on working-set changes (cycling guard).

    Returns
    -------
    (code, changes)
        ``code``: :data:`DASET_OPTIMAL`, :data:`DASET_INFEASIBLE`, :data:`DASET_MAX_ITER` or
        :data:`DASET_NUMERICAL`; ``changes``: rows added plus rows removed.
    """
    m = s0.shape[0]
    iv = ws.iv
    W = ws.W
    lam = ws.lam
    ls = ws.lam_star
    s = ws.s
    in_W = ws.in_W
    for i in range(m):
        v = s0[i]
        if v != v:
            return DASET_NUMERICAL, 0
        if v == -np.inf:
            return DASET_INFEASIBLE, 0
    n_max = W.shape[0] - 1
    if iv[_SING] >= iv[_NW] or iv[_SING] < -1:  # (an all-zero buffer is an empty set)
        iv[_SING] = -1
    valid = 0 <= iv[_NW] <= n_max
    if valid:  # rows in range, factor pivots positive (e.g. not a half-reset buffer)
        for j in range(iv[_NW]):
            if W[j] < 0 or W[j] >= m or in_W[W[j]] != 1 or (
                    not ws.D[j] > 0.0 and j != iv[_SING]):
                valid = False
                break
    if not valid:  # not a workspace state: start cold
        for i in range(m):
            in_W[i] = 0
        iv[_NW] = 0
        iv[_SING] = -1
        iv[_NUPD] = 0
    changes = 0
    _drop_singular(ws)
    j = 0
    while j < iv[_NW]:  # rows without a bound this step cannot stay
        if s0[W[j]] == np.inf:
            _remove(ws, j)
            _drop_singular(ws)
            changes += 1
        else:
            j += 1
    if iv[_NUPD] > REFACTOR_EVERY:
        _refactor(ws, Hs)
    for j in range(iv[_NW]):
        if lam[j] < 0.0:
            lam[j] = 0.0
    code = DASET_MAX_ITER
    best = np.inf
    stall = 0
    bland = False
    iv[_NADD] = 0
    while True:
        k = iv[_NW]
        if iv[_SING] >= 0:  # dependent row pending: pure dual step along the null vector
            _singular_direction(ws)
            r = -1
            alpha = np.inf
            for i in range(k):
                p = ls[i]
                if p < -P_TOL:
                    a = lam[i] / -p
                    if a < alpha:
                        alpha = a
                        r = i
            if r < 0:
                _drop_singular(ws)
                code = DASET_INFEASIBLE
                break
            if changes >= max_iter:
                _drop_singular(ws)
                break
            for i in range(k):
                lam[i] += alpha * ls[i]
            iv[_SING] = -1
            _remove(ws, r)
            changes += 1
            continue
        _solve_star(ws, s0)
        r = -1
        alpha = np.inf
        for i in range(k):
            lsi = ls[i]
            if lsi < -tol:
                li = lam[i]
                a = li / (li - lsi)
                if a < alpha:
                    alpha = a
                    r = i
        if r >= 0:  # dual infeasible: step towards lam* until a multiplier reaches zero
            if changes >= max_iter:
                break
            for i in range(k):
                lam[i] += alpha * (ls[i] - lam[i])
            _remove(ws, r)
            changes += 1
            continue
        f = 0.0  # dual objective at lam* (= 1/2 s0_W^T lam*), decreasing between adds
        for i in range(k):
            lam[i] = ls[i]
            f += s0[W[i]] * ls[i]
        f *= 0.5
        if f < best - 1e-14 * (1.0 + abs(best if best < np.inf else 0.0)):
            best = f
            stall = 0
        else:
            stall += 1
            if stall > CYCLE_TOL:
                bland = True
        for i in range(m):
            s[i] = s0[i]
        for j in range(k):
            lj = lam[j]
            h = Hs[W[j]]
            for i in range(m):
                s[i] += lj * h[i]
        add = -1
        worst = -tol
        for i in range(m):
            if s[i] < worst and in_W[i] == 0:
                add = i
                if bland:
                    break
                worst = s[i]
        if add < 0:
            code = DASET_OPTIMAL
            break
        if changes >= max_iter:
            break
        _add(ws, Hs, add, 0.0)
        iv[_NADD] += 1
        changes += 1
    return code, changes


@njit_fast
def daset_slacks(G: np.ndarray, w: np.ndarray, g: np.ndarray, s0: np.ndarray) -> None:
    """``s0 = g + G w`` (the slacks of ``xi = -w``), ``+inf`` where ``g`` is ``+inf``."""
    m, n = G.shape
    for i in range(m):
        gi = g[i]
        if gi == np.inf:
            s0[i] = np.inf
            continue
        v = gi
        for j in range(n):
            v += G[i, j] * w[j]
        s0[i] = v


@njit_fast
def _primal(G: np.ndarray, w: np.ndarray, ws: DASetWorkspace, xi: np.ndarray) -> None:
    """``xi = -w - G_W^T lam_W``."""
    n = G.shape[1]
    for i in range(n):
        xi[i] = -w[i]
    for j in range(ws.iv[_NW]):
        lj = ws.lam[j]
        row = G[ws.W[j]]
        for i in range(n):
            xi[i] -= lj * row[i]


@njit_fast
def _active_residual(G: np.ndarray, g: np.ndarray, ws: DASetWorkspace, xi: np.ndarray
                     ) -> float:
    """``y[j] = G_Wj xi - g_Wj`` for the working rows; returns ``max |y|``."""
    n = G.shape[1]
    worst = 0.0
    for j in range(ws.iv[_NW]):
        row = ws.W[j]
        v = -g[row]
        for i in range(n):
            v += G[row, i] * xi[i]
        ws.y[j] = v
        if abs(v) > worst:
            worst = abs(v)
    return worst


@njit_fast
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


@njit_fast
def _refine(G: np.ndarray, ws: DASetWorkspace, xi: np.ndarray) -> None:
    """One step of iterative refinement on the residual ``y = G_W xi - g_W`` left in
    ``ws.y`` by :func:`_active_residual`: ``Hs_WW delta = y``, ``lam_W += delta``,
    ``xi -= G_W^T delta`` (then ``G_W xi = g_W`` up to the factor's accuracy)."""
    _solve_y(ws)
    k = ws.iv[_NW]
    d = ws.lam_star
    n = G.shape[1]
    for j in range(k):
        dj = d[j]
        ws.lam[j] += dj
        row = G[ws.W[j]]
        for i in range(n):
            xi[i] -= dj * row[i]


@njit_fast
def daset_solve(G: np.ndarray, Hs: np.ndarray, w: np.ndarray, g: np.ndarray, s0: np.ndarray,
                ws: DASetWorkspace, tol: float, max_iter: int, xi: np.ndarray,
                lam: np.ndarray, verify: bool = False) -> tuple[int, int, int]:
    """Solve ``min 1/2 ||xi||^2 + w^T xi  s.t.  G xi <= g`` from the working set in ``ws``.

    Parameters
    ----------
    G : ndarray, shape (m, n)
        Unit-norm constraint rows.
    Hs : ndarray, shape (m, m)
        ``G G^T``.
    w : ndarray, shape (n,)
        Linear term.
    g : ndarray, shape (m,)
        Right-hand sides; ``+inf`` rows are ignored.
    s0 : ndarray, shape (m,)
        ``g + G w`` (``+inf`` where ``g`` is), e.g. from :func:`daset_slacks`.
    ws : DASetWorkspace
        Warm start on entry (see :func:`daset_solve_dual`), the solution's working set and
        factor on exit.
    tol : float
        Primal/dual tolerance in the units of ``g`` (e.g. ``gi_tolerance(w, g)``).
    max_iter : int
        Cap on working-set changes.
    xi : ndarray, shape (n,)
        Output: the solution (the last iterate's primal point when not optimal).
    lam : ndarray, shape (m,)
        Output: multipliers per row (``>= 0``).
    verify : bool
        Always recompute the slacks of all rows from ``G`` (``O(m n)``) before accepting.
        Without it they are recomputed only when the smallest pivot is below
        :data:`PIVOT_TOL` or the active rows needed refinement.

    Returns
    -------
    (code, changes, n_active)
        ``code`` 0 optimal, 2 infeasible, 3 iteration cap, 4 numerical (the primal residual
        of the active rows stayed above ``tol`` after one refinement step, or a row
        recomputed from ``G`` is violated by more than ``tol``); on any code but 0 the
        caller should fall back to ``gi_solve``. Optimal means: ``xi = -w - G^T lam``
        exactly (up to rounding), ``lam >= 0``, ``|G_W xi - g_W| <= tol`` on the working
        rows and slacks ``>= -tol`` on the others.
    """
    code, changes = daset_solve_dual(Hs, s0, ws, tol, max_iter)
    _primal(G, w, ws, xi)
    k = ws.iv[_NW]
    if code == DASET_OPTIMAL and k > 0:
        full = verify
        dmin = np.inf
        for j in range(k):
            if ws.D[j] < dmin:
                dmin = ws.D[j]
        if dmin < PIVOT_TOL:
            full = True
        res = _active_residual(G, g, ws, xi)
        if res > tol:
            full = True
            _refine(G, ws, xi)
            res = _active_residual(G, g, ws, xi)
            if res > tol:
                code = DASET_NUMERICAL
            for j in range(k):
                if ws.lam[j] < -tol:
                    code = DASET_NUMERICAL
        if full and code == DASET_OPTIMAL:  # slacks of the other rows straight from G
            m, n = G.shape
            for i in range(m):
                if ws.in_W[i] == 1 or g[i] == np.inf:
                    continue
                v = g[i]
                for j in range(n):
                    v -= G[i, j] * xi[j]
                if v < -tol:
                    code = DASET_NUMERICAL
                    break
    for i in range(lam.shape[0]):
        lam[i] = 0.0
    for j in range(k):
        lj = ws.lam[j]
        lam[ws.W[j]] = lj if lj > 0.0 else 0.0
    return code, changes, k


@njit_fast
def _z_update(Ps: np.ndarray, W: np.ndarray, v: np.ndarray, k: int, transposed: bool,
              z: np.ndarray) -> None:
    """``z -= Ps[:, W[:k]] v[:k]``."""
    n = z.shape[0]
    for j in range(k):
        vj = v[j]
        c = W[j]
        if transposed:
            row = Ps[c]
            for i in range(n):
                z[i] -= vj * row[i]
        else:
            for i in range(n):
                z[i] -= vj * Ps[i, c]


@njit_fast
def daset_solve_z(Ms: np.ndarray, Ps: np.ndarray, Hs: np.ndarray, gt: np.ndarray,
                  s0: np.ndarray, z0: np.ndarray, ws: DASetWorkspace, tol: float,
                  max_iter: int, z: np.ndarray, lam: np.ndarray, verify: bool = False,
                  transposed: bool = False) -> tuple[int, int, int]:
    """:func:`daset_solve` in the original variables: no whitening, no triangular solves.

    For ``min 1/2 z^T E z + F^T z  s.t.  Ms z <= gt`` with rows scaled so that
    ``Hs = Ms E^-1 Ms^T`` has a unit diagonal (``lagmpc.qp._setup.DenseQPData``: ``Ms``,
    ``Ps = E^-1 Ms^T``, ``Hs``), the dual is the same as that of the whitened QP, so the
    iterations are those of :func:`daset_solve_dual`; the solution is
    ``z = z0 - Ps[:, W] lam_W`` (``O(n |W|)``) and its certificate is the residual
    ``Ms_W z - gt_W`` of the active rows computed from ``Ms`` (refined once if above
    ``tol``), plus the slacks of all rows from ``Ms`` when the smallest pivot is below
    :data:`PIVOT_TOL` or ``verify``. A compiled step that has ``z0``, ``gt`` and the slacks
    ``s0 = gt - Ms z0`` saves the ``O(n^2)`` whitening ``w = -R z0`` and back-substitution
    ``z = R^-1 xi`` of :func:`daset_solve`.

    Parameters
    ----------
    Ms : ndarray, shape (m, n)
        Scaled constraint rows.
    Ps : ndarray, shape (n, m)
        ``E^-1 Ms^T`` (its transpose, shape (m, n), with ``transposed``: the columns used
        are then contiguous rows).
    Hs : ndarray, shape (m, m)
        ``Ms E^-1 Ms^T``.
    gt : ndarray, shape (m,)
        Scaled right-hand sides (``+inf``: no bound).
    s0 : ndarray, shape (m,)
        ``gt - Ms z0`` (``+inf`` where ``gt`` is).
    z0 : ndarray, shape (n,)
        Unconstrained minimiser ``-E^-1 F`` (not modified).
    ws, tol, max_iter, lam, verify
        As :func:`daset_solve` (``tol`` in the units of ``gt``).
    transposed : bool
        ``Ps`` is given as ``Ps^T``.
    z : ndarray, shape (n,)
        Output: the solution (the last iterate when not optimal).

    Returns
    -------
    (code, changes, n_active)
        As :func:`daset_solve`.
    """
    code, changes = daset_solve_dual(Hs, s0, ws, tol, max_iter)
    n = z0.shape[0]
    k = ws.iv[_NW]
    for i in range(n):
        z[i] = z0[i]
    _z_update(Ps, ws.W, ws.lam, k, transposed, z)
    if code == DASET_OPTIMAL and k > 0:
        full = verify
        for j in range(k):
            if ws.D[j] < PIVOT_TOL:
                full = True
        res = _active_residual(Ms, gt, ws, z)
        if res > tol:
            full = True
            _solve_y(ws)
            d = ws.lam_star
            for j in range(k):
                ws.lam[j] += d[j]
            _z_update(Ps, ws.W, d, k, transposed, z)
            res = _active_residual(Ms, gt, ws, z)
            if res > tol:
                code = DASET_NUMERICAL
            for j in range(k):
                if ws.lam[j] < -tol:
                    code = DASET_NUMERICAL
        if full and code == DASET_OPTIMAL:
            m = Ms.shape[0]
            for i in range(m):
                if ws.in_W[i] == 1 or gt[i] == np.inf:
                    continue
                v = gt[i]
                for j in range(n):
                    v -= Ms[i, j] * z[j]
                if v < -tol:
                    code = DASET_NUMERICAL
                    break
    for i in range(lam.shape[0]):
        lam[i] = 0.0
    for j in range(k):
        lj = ws.lam[j]
        lam[ws.W[j]] = lj if lj > 0.0 else 0.0
    return code, changes, k


@njit_fast
def daset_exact_solve(G: np.ndarray, Hs: np.ndarray, w: np.ndarray, g: np.ndarray,
                      s0: np.ndarray, ws: DASetWorkspace, tol: float, max_iter: int,
                      xi: np.ndarray, lam: np.ndarray, gwf: np.ndarray, gwi: np.ndarray,
                      verify: bool = False) -> tuple[int, int, int, int]:
    """:func:`daset_solve` with the exact fallback: the drop-in for ``gi_solve`` in a step.

    Same arguments as :func:`daset_solve` (``s0`` is not modified), plus ``gi_solve``'s work
    buffers ``gwf, gwi`` (:func:`~lagmpc.qp._gi.gi_workspace`; only touched by the
    fallback, so a caller can share them with its own ``gi_solve``). When the dual
    active-set method does not certify an optimum, ``gi_solve`` (cap ``10 (n + m)``) solves
    the QP warm-started from the current working rows, and the workspace is re-factorised
    for its active set so that the next call warm-starts from it.

    Returns
    -------
    (code, changes, n_active, fallback)
        ``code`` is ``gi_solve``'s when it ran (0 optimal, 2 infeasible, 3 iteration cap),
        else 0; ``changes`` counts both methods' working-set changes; ``fallback`` is the
        dual active-set code that triggered the fallback (0: none).
    """
    code, changes, k = daset_solve(G, Hs, w, g, s0, ws, tol, max_iter, xi, lam, verify)
    if code == DASET_OPTIMAL:
        return code, changes, k, 0
    m, n = G.shape
    s = ws.s
    for i in range(m):
        s[i] = s0[i]
    nw = ws.iv[_NW]
    for j in range(nw):
        ws.rows[j] = ws.W[j]
    gcode, its, q = gi_solve(G, Hs, g, w, s, ws.rows, nw, tol, 10 * (n + m), xi, lam, gwf,
                             gwi)
    nr = 0
    for i in range(m):
        if lam[i] > 0.0 and nr < ws.rows.shape[0]:
            ws.rows[nr] = i
            ws.lam_star[nr] = lam[i]
            nr += 1
    daset_set_working(ws, Hs, ws.rows, nr, ws.lam_star)
    return gcode, changes + its, q, code


@dataclass(frozen=True, eq=False)
class WhitenedResult:
    """Result of :meth:`WarmDualActiveSet.solve`.

    Attributes
    ----------
    xi : ndarray, shape (n,)
        Solution of the whitened QP.
    multipliers : ndarray, shape (m,)
        Multipliers per row (``>= 0``).
    status : QPStatus
        Status of the answer returned (after the fallback, if one ran).
    iterations : int
        Working-set changes of the dual active-set method (plus those of ``gi_solve``
        when it ran).
    n_active : int
        Rows with a positive multiplier.
    fallback : bool
        Whether the dual active-set method failed (``code``) and ``gi_solve`` answered.
    code : int
        The dual active-set method's own code (``DASET_*``).
    """

    xi: np.ndarray
    multipliers: np.ndarray
    status: QPStatus
    iterations: int
    n_active: int
    fallback: bool
    code: int


class WarmDualActiveSet:
    """``min 1/2 ||xi||^2 + w^T xi  s.t.  G xi <= g`` for a sequence of ``(w, g)``.

    Each solve starts from the working set and factor of the previous one
    (:func:`daset_solve`); when the dual active-set method does not certify an optimum it
    falls back to the restart solver :func:`~lagmpc.qp._gi.gi_solve` and re-factorises that
    solver's active set for the next call.

    Parameters
    ----------
    G : array_like, shape (m, n)
        Constraint rows of unit Euclidean norm.
    Hs : array_like, shape (m, m), optional
        ``G G^T`` (default: computed here).
    max_iter : int, optional
        Cap on working-set changes per solve (default ``10 (n + m)``, as ``ActiveSetSolver``);
        the fallback ``gi_solve`` always has ``10 (n + m)``.
    verify : bool
        Recompute all slacks from ``G`` before accepting every solution (see
        :func:`daset_solve`).

    Examples
    --------
    >>> import numpy as np
    >>> qp = WarmDualActiveSet(np.array([[1.0, 0.0], [0.0, 1.0]]))
    >>> r = qp.solve(np.array([-2.0, -3.0]), np.array([1.0, 1.0]))
    >>> r.status.value, r.xi.tolist(), r.multipliers.tolist()
    ('optimal', [1.0, 1.0], [1.0, 2.0])
    """

    def __init__(self, G: FloatArray, *, Hs: FloatArray | None = None,
                 max_iter: int | None = None, verify: bool = False) -> None:
        G = as_float_array("G", G, ndim=2)
        m, n = G.shape
        if n == 0:
            raise ValueError("Parameter G must have at least one column")
        if m and np.abs(np.linalg.norm(G, axis=1) - 1.0).max() > 1e-12:
            raise ValueError("Parameter G must have rows of unit norm")
        Hs = G @ G.T if Hs is None else as_float_array("Hs", Hs, shape=(m, m))
        self.G = np.ascontiguousarray(G)
        self.Hs = np.ascontiguousarray(Hs)
        self.n, self.m = n, m
        self.max_iter = 10 * (n + m) if max_iter is None else as_int("max_iter", max_iter,
                                                                        minimum=1)
        self.verify = bool(verify)
        self.ws = make_workspace(n, m)
        self._gwf, self._gwi = gi_workspace(n, m)
        self._s0 = np.empty(m)

    def reset(self) -> None:
        """Forget the working set (the next solve starts cold)."""
        daset_reset(self.ws)

    def solve(self, w: FloatArray, g: FloatArray) -> WhitenedResult:
        """Solve for one right-hand side.

        Parameters
        ----------
        w : array_like, shape (n,)
            Linear term (finite).
        g : array_like, shape (m,)
            Right-hand sides; ``+inf`` marks a row without a bound; no NaN or ``-inf``.
        """
        w = np.ascontiguousarray(as_float_array("w", w, shape=(self.n,)))
        g = np.ascontiguousarray(np.asarray(g, dtype=float))
        if g.shape != (self.m,):
            raise ValueError(f"Parameter g has shape {g.shape} but should be ({self.m},)")
        if not np.isfinite(w).all():
            raise ValueError("Parameter w contains NaN or inf")
        if np.isnan(g).any() or (g == -np.inf).any():
            raise ValueError("Parameter g contains NaN or -inf")
        finite = np.isfinite(g)
        tol = 1e-12 * (1.0 + float(np.abs(w).max(initial=0.0))
                       + float(np.abs(g[finite]).max(initial=0.0)))  # = gi_tolerance
        xi = np.empty(self.n)
        lam = np.zeros(self.m)
        daset_slacks(self.G, w, g, self._s0)
        if self.m == 0 or self._s0.min() >= -tol:  # the unconstrained minimiser is feasible
            return WhitenedResult(-w, lam, QPStatus.OPTIMAL, 0, 0, False, DASET_OPTIMAL)
        gcode, changes, _, code = daset_exact_solve(self.G, self.Hs, w, g, self._s0, self.ws,
                                                    tol, self.max_iter, xi, lam, self._gwf,
                                                    self._gwi, self.verify)
        fallback = code != DASET_OPTIMAL
        status = {DASET_OPTIMAL: QPStatus.OPTIMAL, DASET_INFEASIBLE: QPStatus.INFEASIBLE,
                  DASET_MAX_ITER: QPStatus.ITERATION_LIMIT}.get(gcode,
                                                                QPStatus.NUMERICAL_ERROR)
        return WhitenedResult(xi, lam, status, int(changes), int(np.count_nonzero(lam > 0)),
                              fallback, int(code))

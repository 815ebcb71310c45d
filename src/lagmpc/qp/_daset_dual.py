"""The dual iterations of the warm-started dual active-set method (numba-compatible).

:func:`daset_solve_dual` minimises the dual of the whitened QP of :mod:`lagmpc.qp._gi`,

    min_{lam >= 0}  1/2 lam^T Hs lam + s0^T lam,          s0 = g + G w,

whose gradient ``s = s0 + Hs lam`` is the vector of primal slacks ``g - G xi`` of
``xi = -w - G^T lam``, by the method of DAQP (Arnstrom, Bemporad and Axehill, "A dual
active-set solver for embedded quadratic programming using recursive LDL' updates", IEEE
TAC 67(8), 2022), from the working set and factor kept in a
:class:`~lagmpc.qp._daset_factor.DASetWorkspace`. A dual iterate ``lam_W >= 0`` moves towards
the minimiser ``lam*`` of the dual on ``W``:

* ``lam*`` has a negative entry: step from ``lam`` towards ``lam*`` until the first entry
  reaches zero and remove that row (the dual objective decreases along the segment);
* ``lam* >= 0``: take it; if some row outside ``W`` has slack ``s_i < -tol`` add the most
  violated one (with ``lam_i = 0``), else ``lam*`` is optimal;
* the added row is (numerically) dependent on ``W`` (new pivot ``D < SING_TOL``): move along
  the null vector ``p`` of ``Hs[W+i, W+i]`` (``G_W^T p = 0``, ``p_i = 1``) until a
  multiplier reaches zero and remove it -- Goldfarb and Idnani's pure dual step. If no entry
  of ``p`` is negative, ``p >= 0`` with ``G^T p = 0`` and ``s0^T p < 0`` is a Farkas
  certificate: the QP is infeasible.

On entry it checks dual feasibility of the kept set (``lam*`` of the new right-hand side,
dropping rows whose multiplier would turn negative) and primal feasibility (adding violated
rows) with no refactorisation. Every pass of the loop either changes the working set
(counted against ``max_iter``) or returns, so a solve costs at most ``(max_iter + 1)``
passes of ``O(m |W| + |W|^2)``.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit_fast_inner
from ._daset_factor import (
    _NADD,
    _NUPD,
    _NW,
    _SING,
    P_TOL,
    DASetWorkspace,
    _add,
    _drop_singular,
    _refactor,
    _remove,
    _singular_direction,
    _solve_star,
)
from .spec import (
    CYCLE_TOL,
    DASET_NUMERICAL,
    DOUBLE,
    GI_INFEASIBLE,
    GI_MAX_ITER,
    GI_OPTIMAL,
    REFACTOR_EVERY,
)

__all__ = ["daset_solve_dual"]

DASET_OPTIMAL = GI_OPTIMAL
DASET_INFEASIBLE = GI_INFEASIBLE
DASET_MAX_ITER = GI_MAX_ITER
_CYCLE_REL = DOUBLE.da_cycle_rel


@njit_fast_inner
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
    j = int(np.int64(0))  # int64 from the start: a literal compiles _remove twice (jit notes)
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
            r = int(np.int64(-1))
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
        r = int(np.int64(-1))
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
        if f < best - _CYCLE_REL * (1.0 + abs(best if best < np.inf else 0.0)):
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

"""Warm-started dual active-set method with recursive LDL' updates (numba-compatible).

Solves the whitened QP of :mod:`lagmpc.qp._gi`,

    min 1/2 ||xi||^2 + w^T xi   s.t.   G xi <= g          (G: unit rows, Hs = G G^T),

through its dual in the multipliers alone (:mod:`lagmpc.qp._daset_dual`, the method of
DAQP), keeping the working set and the ``L D L^T`` factor of its Gram matrix between calls
(:mod:`lagmpc.qp._daset_factor`). This module forms the primal solution and certifies it:
:func:`daset_solve` in the whitened variables, :func:`daset_solve_z` in the original ones,
:func:`daset_exact_solve` with the exact fallback.

Accuracy. The Gram matrix ``Hs[W, W]`` squares the conditioning of the active rows, which
the primal QR of :mod:`lagmpc.qp._gi` avoids. :func:`daset_solve` therefore certifies its
answer in the primal: it forms ``xi`` and the residual ``G_W xi - g_W`` of the active rows
directly from ``G``; above ``tol`` it applies one step of iterative refinement (as DAQP
does for near-singular factors) and, if the residual is still above ``tol`` or a multiplier
turned negative, returns :data:`~lagmpc.qp.spec.DASET_NUMERICAL`. Together with the
iteration cap (cycling guard) and a proof of infeasibility this tells the caller to fall back
to the restart solver ``gi_solve``, which is exact on nearly dependent active sets.

All arrays are preallocated in a :class:`~lagmpc.qp._daset_factor.DASetWorkspace`; the
kernels allocate nothing and every loop is bounded by ``max_iter`` or the array sizes
(plain loops, portable to C). The primal point costs ``O(n |W|)`` and its certificate
``O(n |W|)`` (``O(m n)`` when the slacks are recomputed from ``G``). Codes and tolerances:
:mod:`lagmpc.qp.spec`.
"""

from __future__ import annotations

import numpy as np

from ..jit import njit_fast, njit_fast_inner
from ._daset_dual import daset_solve_dual
from ._daset_factor import (
    _NW,
    DASetWorkspace,
    _solve_y,
    daset_reset,
    daset_set_working,
    make_workspace,
    workspace_sizes,
    workspace_views,
)
from ._gi import gi_solve
from .spec import (
    DASET_NUMERICAL,
    GI_INFEASIBLE,
    GI_MAX_ITER,
    GI_OPTIMAL,
    PIVOT_TOL,
    exact_iteration_cap,
)

__all__ = [
    "DASET_INFEASIBLE",
    "DASET_MAX_ITER",
    "DASET_NUMERICAL",
    "DASET_OPTIMAL",
    "DASetWorkspace",
    "daset_exact_solve",
    "daset_primal_z",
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

DASET_OPTIMAL = GI_OPTIMAL
DASET_INFEASIBLE = GI_INFEASIBLE  # Farkas certificate found (dual unbounded)
DASET_MAX_ITER = GI_MAX_ITER  # iteration cap (cycling guard)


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


@njit_fast_inner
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


@njit_fast_inner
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


@njit_fast_inner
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


@njit_fast_inner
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
    code = daset_primal_z(Ms, Ps, gt, z0, ws, tol, z, lam, code, verify, transposed)
    return code, changes, ws.iv[_NW]


@njit_fast_inner
def daset_primal_z(Ms: np.ndarray, Ps: np.ndarray, gt: np.ndarray, z0: np.ndarray,
                   ws: DASetWorkspace, tol: float, z: np.ndarray, lam: np.ndarray, code: int,
                   verify: bool, transposed: bool) -> int:
    """The second half of :func:`daset_solve_z`: after :func:`daset_solve_dual` returned
    ``code`` for the working set in ``ws``, the primal point ``z = z0 - Ps[:, W] lam_W``, its
    certificate and the multipliers per row ``lam``; returns the final code (arguments as
    :func:`daset_solve_z`; ``ws.iv[0]`` is the number of active rows). A compiled step calls
    the two halves itself: numba re-optimises a callee's machine code in every caller, and
    the dual iterations are the largest part of the step."""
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
    return code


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
    gcode, its, q = gi_solve(G, Hs, g, w, s, ws.rows, nw, tol, exact_iteration_cap(n, m), xi,
                             lam, gwf,
                             gwi)
    nr = int(np.int64(0))
    for i in range(m):
        if lam[i] > 0.0 and nr < ws.rows.shape[0]:
            ws.rows[nr] = i
            ws.lam_star[nr] = lam[i]
            nr += 1
    daset_set_working(ws, Hs, ws.rows, nr, ws.lam_star)
    return gcode, changes + its, q, code

"""The compiled online step: small numba kernels mirroring :class:`~lagmpc.control.online.OnlineQP`.

Calling convention. The data of a step travel as two flat buffers (floats ``fb``, integers
``ib``) whose layout is named, not positional: :class:`Dim` names the sizes at the head of
``ib``, :class:`FSlot` and :class:`ISlot` the arrays, whose offsets follow the sizes in ``ib``.
:func:`lagmpc.control.compiled.pack` writes them from a named
:class:`~lagmpc.control.compiled.KernelData` and :func:`~lagmpc.control.compiled.unpack`
reads them back (the tests round-trip them). Why not pass the named tuple itself: numba
types every argument on every call, and a 25-array tuple costs 3-6 us of dispatch against
0.3-0.5 us for a few flat arrays (``python benchmarks/numba_dispatch.py`` on this project's
machine), about the cost of the whole unconstrained step.

Entry kernels. A step is one call of :func:`step_hildreth` or :func:`step_active_set` (by
the design's primary solver), all with the same arguments: the feedback state, the
unconstrained point, the right-hand sides and the slacks (:func:`_prepare`), the primary
solver, the projection onto the hard bounds and the memory update (:func:`_commit`). What a
step needs only when a solver fails is a separate kernel that the caller runs on the code
returned: :func:`resume_exact` (the active-set fallback after Hildreth's sweep cap,
``StepCode.EXACT``) and :func:`resume_rescue` (the whitened Goldfarb-Idnani solve when the
dual active-set method does not certify an optimum, ``StepCode.RESCUE``); each picks up the
workspace where the previous call left it. numba compiles a kernel, with everything it calls,
at its first call (or loads it from its cache), so a design compiles only the solvers it
uses: the dual active-set method and Goldfarb-Idnani's method are most of the machine code,
and a Hildreth design whose sweeps converge never compiles them. The split costs one more
dispatch (about 0.3 us) only on the steps that need a fallback.

The codes it returns and writes (:class:`~lagmpc.control.step_spec.StepCode`,
:class:`~lagmpc.control.step_spec.StatusCode`,
:class:`~lagmpc.control.step_spec.FallbackCode`) and every buffer layout are those of
:mod:`lagmpc.control.step_spec`. A step either completes (``StepCode.DONE``) or leaves the
controller state untouched: ``EXACT`` and ``RESCUE`` ask for the next kernel, ``DEFER`` for
the reference step (the failure policy other than the active-set fallback, or the active-set
method itself failing), so the failure policy has one definition, in :meth:`OnlineQP.apply_policy
<lagmpc.control.online.OnlineQP.apply_policy>`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..jit import njit_fast, njit_fast_inner
from ..qp._daset import (
    daset_exact_solve,
    daset_primal_z,
    daset_reset,
    daset_solve_dual,
    workspace_views,
)
from ..qp._hildreth_kernel import hildreth_sweeps
from ..qp.spec import GI_OPTIMAL, exact_iteration_cap, exact_tolerance
from ._kernel_blocks import (
    feedback_state,
    fview,
    iview,
    rhs,
    seg,
    slacks,
    unconstrained,
)
from .step_spec import (
    O_BASE,
    S_BASE,
    W_BASE,
    WI_BASE,
    Dim,
    FallbackCode,
    FSlot,
    InfoSlot,
    ISlot,
    OutSlot,
    StateSlot,
    StatusCode,
    StepCode,
    WorkISlot,
    WorkSlot,
)

__all__ = ["resume_exact", "resume_rescue", "step_active_set", "step_hildreth"]

STEP_DONE = int(StepCode.DONE)
STEP_DEFER = int(StepCode.DEFER)
STEP_BAD_X = int(StepCode.BAD_X)
STEP_BAD_R = int(StepCode.BAD_R)
STEP_OVERFLOW = int(StepCode.OVERFLOW)
STEP_BAD_SHAPE = int(StepCode.BAD_SHAPE)
STEP_EXACT = int(StepCode.EXACT)
STEP_RESCUE = int(StepCode.RESCUE)
STATUS_OPTIMAL = int(StatusCode.OPTIMAL)
STATUS_ITERATION_LIMIT = int(StatusCode.ITERATION_LIMIT)
FALLBACK_NONE = int(FallbackCode.NONE)
FALLBACK_ACTIVE_SET = int(FallbackCode.ACTIVE_SET)
_SOLVED = -1
""":func:`_prepare`: the unconstrained point is the solution (feasible, or no rows)."""
_CONSTRAINED = -2
""":func:`_prepare`: the unconstrained point violates a row; a solver must run."""


@njit_fast_inner
def _prepare(x: np.ndarray, r: np.ndarray, fb: np.ndarray, ib: np.ndarray, st: np.ndarray,
             wf: np.ndarray) -> int:
    """The step up to the solver: argument checks, feedback state, unconstrained point, and
    with constraint rows their right-hand sides, slacks and starting multipliers (the
    workspace's ``XA``, ``Z``, ``P``, ``GT``, ``K``, ``LAM``); the state is only read.

    Returns ``StepCode.BAD_SHAPE`` (``x`` not of length ``N``, or ``r`` not of length ``Q``,
    ``NR`` in preview mode), ``BAD_X``, ``BAD_R``, ``OVERFLOW``, or :data:`_SOLVED` /
    :data:`_CONSTRAINED`.
    """
    n, q = ib[Dim.N], ib[Dim.Q]
    preview = ib[Dim.PREVIEW] == 1
    if x.shape[0] != n or r.shape[0] != (ib[Dim.NR] if preview else q):
        return STEP_BAD_SHAPE  # checked before any read: a wrong length would read past
    for i in range(n):
        if not np.isfinite(x[i]):
            return STEP_BAD_X
    for i in range(r.shape[0]):
        if not np.isfinite(r[i]):
            return STEP_BAD_R
    n_eta, n_rows = ib[Dim.NETA], ib[Dim.NROWS]
    n_z, n_x = n_eta + ib[Dim.NS], n + q
    xprev = seg(st, ib, S_BASE + StateSlot.X_PREV)
    has_prev = seg(st, ib, S_BASE + StateSlot.HAS_PREV)[0] > 0.5
    xa = seg(wf, ib, W_BASE + WorkSlot.XA)
    z = seg(wf, ib, W_BASE + WorkSlot.Z)
    feedback_state(x, xprev, has_prev, r, fview(fb, ib, FSlot.C).reshape((q, n)), preview, xa)
    unconstrained(xa, r, fview(fb, ib, FSlot.KX).reshape((n_eta, n_x)),
                  fview(fb, ib, FSlot.KR).reshape((n_eta, ib[Dim.NR])),
                  fview(fb, ib, FSlot.Z0S), preview, z)
    for i in range(n_z):
        if not np.isfinite(z[i]):
            return STEP_OVERFLOW
    if n_rows == 0:
        return _SOLVED
    gt = seg(wf, ib, W_BASE + WorkSlot.GT)
    K = seg(wf, ib, W_BASE + WorkSlot.K)
    rhs(x, seg(st, ib, S_BASE + StateSlot.U_PREV), xprev, has_prev, fview(fb, ib, FSlot.TD),
        iview(ib, ISlot.TDI), iview(ib, ISlot.TDP), iview(ib, ISlot.ORDER),
        iview(ib, ISlot.STARTS), seg(wf, ib, W_BASE + WorkSlot.P), gt)
    smin = slacks(gt, z, xa, fview(fb, ib, FSlot.MS).reshape((n_rows, n_z)),
                  fview(fb, ib, FSlot.MK).reshape((n_rows, n_x)), fview(fb, ib, FSlot.CZ),
                  preview, K)
    if smin != smin:
        return STEP_OVERFLOW
    lam = seg(wf, ib, W_BASE + WorkSlot.LAM)
    if smin >= -fview(fb, ib, FSlot.SCALARS)[0]:  # feasible within tol_E
        for g in range(n_rows):
            lam[g] = 0.0
        return _SOLVED
    lam_st = seg(st, ib, S_BASE + StateSlot.LAM)
    for g in range(n_rows):
        lam[g] = lam_st[g] if ib[Dim.WARM] == 1 else 0.0
    return _CONSTRAINED


@njit_fast_inner
def _hildreth(fb: np.ndarray, ib: np.ndarray, wf: np.ndarray) -> tuple[int, int]:
    """Warm-started Hildreth sweeps from the workspace's multipliers; on convergence
    ``z = z0 - Ps lam``. Returns ``(code, sweeps)``, code 0 converged, 1 sweep cap."""
    n_rows = ib[Dim.NROWS]
    n_z = ib[Dim.NETA] + ib[Dim.NS]
    Hs = fview(fb, ib, FSlot.HS).reshape((n_rows, n_rows))
    K = seg(wf, ib, W_BASE + WorkSlot.K)
    s = seg(wf, ib, W_BASE + WorkSlot.S)
    lam = seg(wf, ib, W_BASE + WorkSlot.LAM)
    for g in range(n_rows):  # s = K + Hs lam
        v = K[g]
        for j in range(n_rows):
            v += Hs[g, j] * lam[j]
        s[g] = v
    scal = fview(fb, ib, FSlot.SCALARS)
    code, sweeps = hildreth_sweeps(Hs, K, s, lam, ib[Dim.MAX_SWEEPS], scal[0], scal[1])
    if code == 0:
        Ps = fview(fb, ib, FSlot.PS).reshape((n_z, n_rows))
        z = seg(wf, ib, W_BASE + WorkSlot.Z)
        for i in range(n_z):
            v = 0.0
            for g in range(n_rows):
                v += Ps[i, g] * lam[g]
            z[i] -= v
    return code, sweeps


@njit_fast_inner
def _tolerance_scale(wf: np.ndarray, ib: np.ndarray) -> float:
    """``max(|Ms z0|, |gt|)`` over the finite rows: the scale of the exact tolerance."""
    gt = seg(wf, ib, W_BASE + WorkSlot.GT)
    K = seg(wf, ib, W_BASE + WorkSlot.K)
    smax = 0.0
    for g in range(gt.shape[0]):
        if gt[g] < np.inf:
            smax = max(smax, abs(gt[g] - K[g]), abs(gt[g]))
    return smax


@njit_fast_inner
def _exact_args(fb: np.ndarray, ib: np.ndarray, wf: np.ndarray, wi: np.ndarray) -> tuple[Any, ...]:
    """The arguments of :func:`lagmpc.qp._daset.daset_solve_z` (as
    ``(Ms, Ps, Hs, gt, s0, z0, ws, tol, max_iter, z, lam)``) on the kernel's own scaled rows
    and slacks (the exact solve warm-started from the previous step's working set *and
    its factor*: a dual active-set method with LDL' updates of the working set's Gram
    matrix, in the style of DAQP); its workspace (``WorkSlot.DASET``, ``WorkISlot.DASET``)
    persists between steps and is emptied here without warm start.

    The entry kernels call the solver's two halves themselves with these arguments (rather
    than through a function that also calls it): numba re-optimises and re-emits the machine
    code of a callee in every caller up the chain, and the dual active-set iterations are
    the largest part of the step.
    """
    n_rows = ib[Dim.NROWS]
    n_z = ib[Dim.NETA] + ib[Dim.NS]
    ws = workspace_views(seg(wf, ib, W_BASE + WorkSlot.DASET),
                         seg(wi, ib, WI_BASE + WorkISlot.DASET), n_z, n_rows)
    if ib[Dim.WARM] == 0:
        daset_reset(ws)
    return (fview(fb, ib, FSlot.MS).reshape((n_rows, n_z)),
            fview(fb, ib, FSlot.PS).reshape((n_z, n_rows)),
            fview(fb, ib, FSlot.HS).reshape((n_rows, n_rows)), seg(wf, ib, W_BASE + WorkSlot.GT),
            seg(wf, ib, W_BASE + WorkSlot.K), seg(wf, ib, W_BASE + WorkSlot.Z), ws,
            exact_tolerance(_tolerance_scale(wf, ib), 0.0), exact_iteration_cap(n_z, n_rows),
            seg(wf, ib, W_BASE + WorkSlot.XI), seg(wf, ib, W_BASE + WorkSlot.LAM))


@njit_fast_inner
def _rescue_args(fb: np.ndarray, ib: np.ndarray, wf: np.ndarray, wi: np.ndarray) -> tuple[Any, ...]:
    """After the dual active-set method did not certify an optimum (``Z`` still holds
    ``z0``): the whitened linear term ``WV = -R z0`` and the arguments of the whitened exact
    solve :func:`~lagmpc.qp._daset.daset_exact_solve` (Goldfarb-Idnani's method with its
    buffers ``WorkSlot.GI``/``WorkISlot.GI``, which also refactorises the working set for the
    next step)."""
    n_rows = ib[Dim.NROWS]
    n_z = ib[Dim.NETA] + ib[Dim.NS]
    Rf = fview(fb, ib, FSlot.RF).reshape((n_z, n_z))
    z = seg(wf, ib, W_BASE + WorkSlot.Z)
    wv = seg(wf, ib, W_BASE + WorkSlot.WV)
    wmax = 0.0
    for i in range(n_z):
        v = 0.0
        for j in range(i, n_z):
            v -= Rf[i, j] * z[j]
        wv[i] = v
        wmax = max(wmax, abs(v))
    ws = workspace_views(seg(wf, ib, W_BASE + WorkSlot.DASET),
                         seg(wi, ib, WI_BASE + WorkISlot.DASET), n_z, n_rows)
    return (fview(fb, ib, FSlot.G).reshape((n_rows, n_z)),
            fview(fb, ib, FSlot.HS).reshape((n_rows, n_rows)), wv,
            seg(wf, ib, W_BASE + WorkSlot.GT), seg(wf, ib, W_BASE + WorkSlot.K), ws,
            exact_tolerance(wmax, _tolerance_scale(wf, ib)), exact_iteration_cap(n_z, n_rows),
            seg(wf, ib, W_BASE + WorkSlot.XI), seg(wf, ib, W_BASE + WorkSlot.LAM),
            seg(wf, ib, W_BASE + WorkSlot.GI), seg(wi, ib, WI_BASE + WorkISlot.GI))


@njit_fast_inner
def _unwhiten(fb: np.ndarray, ib: np.ndarray, wf: np.ndarray) -> None:
    """``Z = R^-1 XI``: the whitened solution in the original variables."""
    n_z = ib[Dim.NETA] + ib[Dim.NS]
    Rf = fview(fb, ib, FSlot.RF).reshape((n_z, n_z))
    z = seg(wf, ib, W_BASE + WorkSlot.Z)
    xi = seg(wf, ib, W_BASE + WorkSlot.XI)
    for i in range(n_z - 1, -1, -1):
        v = xi[i]
        for j in range(i + 1, n_z):
            v -= Rf[i, j] * z[j]
        z[i] = v / Rf[i, i]


@njit_fast_inner
def _commit(x: np.ndarray, fb: np.ndarray, ib: np.ndarray, st: np.ndarray, wf: np.ndarray,
            out: np.ndarray, info: np.ndarray) -> int:
    """Accept the workspace's ``Z`` and ``LAM``: the multipliers become the warm start, the
    first move ``L0 eta`` is projected onto the hard bounds (as :meth:`OnlineQP.project
    <lagmpc.control.online.OnlineQP.project>`) and applied, the memory advances, and ``info``
    gets the active rows (the caller has written the status, fallback and iterations:
    passing them as arguments would make numba compile one copy per combination of constant
    codes). Returns ``StepCode.DONE``."""
    m, n_eta, n_rows = ib[Dim.M], ib[Dim.NETA], ib[Dim.NROWS]
    lam = seg(wf, ib, W_BASE + WorkSlot.LAM)
    lam_st = seg(st, ib, S_BASE + StateSlot.LAM)
    slack_rows = iview(ib, ISlot.SLACK_ROWS)
    n_active = 0
    for g in range(n_rows):
        lam_st[g] = lam[g]
        if lam[g] > 0.0 and slack_rows[g] == 0:
            n_active += 1
    z = seg(wf, ib, W_BASE + WorkSlot.Z)
    L0 = fview(fb, ib, FSlot.L0).reshape((m, n_eta))
    bnd = fview(fb, ib, FSlot.BOUNDS)
    uprev = seg(st, ib, S_BASE + StateSlot.U_PREV)
    u_out = seg(out, ib, O_BASE + OutSlot.U)
    du_out = seg(out, ib, O_BASE + OutSlot.DU)
    clip = 0.0
    for i in range(m):
        du = 0.0
        for j in range(n_eta):
            du += L0[i, j] * z[j]
        lo = max(bnd[2 * m + i], bnd[i] - uprev[i])
        hi = min(bnd[3 * m + i], bnd[m + i] - uprev[i])
        dc = min(max(du, lo), hi)
        if abs(dc - du) > clip:
            clip = abs(dc - du)
        du_out[i] = dc
        u_out[i] = uprev[i] + dc
        uprev[i] = u_out[i]
    z_out = seg(out, ib, O_BASE + OutSlot.Z)
    for i in range(z.shape[0]):
        z_out[i] = z[i]
    xprev = seg(st, ib, S_BASE + StateSlot.X_PREV)
    for i in range(x.shape[0]):
        xprev[i] = x[i]
    seg(out, ib, O_BASE + OutSlot.CLIP)[0] = clip
    seg(st, ib, S_BASE + StateSlot.HAS_PREV)[0] = 1.0
    info[InfoSlot.N_ACTIVE] = n_active
    return STEP_DONE


@njit_fast_inner
def _exact_info(ib: np.ndarray, info: np.ndarray) -> None:
    """The status and fallback of an exact solution: the active-set fallback after
    Hildreth's cap (``ITERATION_LIMIT``, ``ACTIVE_SET``) or the active-set method's optimum."""
    hildreth = ib[Dim.HILDRETH] == 1
    info[InfoSlot.STATUS] = STATUS_ITERATION_LIMIT if hildreth else STATUS_OPTIMAL
    info[InfoSlot.FALLBACK] = FALLBACK_ACTIVE_SET if hildreth else FALLBACK_NONE


@njit_fast_inner
def _after_exact(x: np.ndarray, fb: np.ndarray, ib: np.ndarray, st: np.ndarray,
                 wf: np.ndarray, out: np.ndarray, info: np.ndarray, code: int,
                 its: int) -> int:
    """After the dual active-set solve of :func:`_exact_args`: :func:`_commit` of its
    solution (``XI``, moved to ``Z``) or ``StepCode.RESCUE``. ``info`` holds the iterations
    so far (Hildreth's sweeps, or 0), to which the solve's changes ``its`` are added when
    the active-set method is the primary solver."""
    if ib[Dim.HILDRETH] == 0:
        info[InfoSlot.ITERATIONS] += its
    if code != GI_OPTIMAL:
        return STEP_RESCUE
    z = seg(wf, ib, W_BASE + WorkSlot.Z)
    xi = seg(wf, ib, W_BASE + WorkSlot.XI)
    for i in range(z.shape[0]):
        z[i] = xi[i]
    _exact_info(ib, info)
    return _commit(x, fb, ib, st, wf, out, info)


@njit_fast
def step_hildreth(x: np.ndarray, r: np.ndarray, fb: np.ndarray, ib: np.ndarray,
                  st: np.ndarray, wf: np.ndarray, wi: np.ndarray, out: np.ndarray,
                  info: np.ndarray) -> int:
    """One control step with Hildreth's method as the primary solver; returns a
    :class:`StepCode` (``EXACT`` after the sweep cap with the active-set fallback, ``DEFER``
    with another failure policy; the sweeps are then in ``info``).

    ``x`` is the plant state (N,) and ``r`` the reference (Q,), or the flattened window (NR,)
    in preview mode; ``st`` is the controller state
    (:class:`~lagmpc.control.step_spec.StateSlot`), ``wf``/``wi`` the workspace
    (:class:`~lagmpc.control.step_spec.WorkSlot`,
    :class:`~lagmpc.control.step_spec.WorkISlot`), ``out`` and ``info`` the outputs
    (:class:`~lagmpc.control.step_spec.OutSlot`, :class:`~lagmpc.control.step_spec.InfoSlot`),
    every segment at the offsets stored in ``ib`` (:func:`lagmpc.control.compiled.pack`).
    """
    info[InfoSlot.STATUS] = STATUS_OPTIMAL
    info[InfoSlot.FALLBACK] = FALLBACK_NONE
    info[InfoSlot.ITERATIONS] = 0
    code = _prepare(x, r, fb, ib, st, wf)
    if code == _SOLVED:
        return _commit(x, fb, ib, st, wf, out, info)
    if code != _CONSTRAINED:
        return code
    hcode, sweeps = _hildreth(fb, ib, wf)
    info[InfoSlot.ITERATIONS] = sweeps
    if hcode == 0:
        return _commit(x, fb, ib, st, wf, out, info)
    return STEP_EXACT if ib[Dim.ACTIVE_SET_FALLBACK] == 1 else STEP_DEFER


@njit_fast
def step_active_set(x: np.ndarray, r: np.ndarray, fb: np.ndarray, ib: np.ndarray,
                    st: np.ndarray, wf: np.ndarray, wi: np.ndarray, out: np.ndarray,
                    info: np.ndarray) -> int:
    """One control step with the active-set method as the primary solver (arguments as
    :func:`step_hildreth`); returns a :class:`StepCode` (``RESCUE`` when the dual
    active-set method does not certify an optimum)."""
    info[InfoSlot.STATUS] = STATUS_OPTIMAL
    info[InfoSlot.FALLBACK] = FALLBACK_NONE
    info[InfoSlot.ITERATIONS] = 0
    code = _prepare(x, r, fb, ib, st, wf)
    if code == _SOLVED:
        return _commit(x, fb, ib, st, wf, out, info)
    if code != _CONSTRAINED:
        return code
    Ms, Ps, Hs, gt, K, z, ws, tol, cap, xi, lam = _exact_args(fb, ib, wf, wi)
    gcode, its = daset_solve_dual(Hs, K, ws, tol, cap)  # = daset_solve_z, by halves
    gcode = daset_primal_z(Ms, Ps, gt, z, ws, tol, xi, lam, gcode, False, False)
    return _after_exact(x, fb, ib, st, wf, out, info, gcode, its)


@njit_fast
def resume_exact(x: np.ndarray, r: np.ndarray, fb: np.ndarray, ib: np.ndarray,
                 st: np.ndarray, wf: np.ndarray, wi: np.ndarray, out: np.ndarray,
                 info: np.ndarray) -> int:
    """After ``StepCode.EXACT`` (same arguments, workspace untouched since): the active-set
    fallback; returns ``DONE`` or ``RESCUE``."""
    Ms, Ps, Hs, gt, K, z, ws, tol, cap, xi, lam = _exact_args(fb, ib, wf, wi)
    gcode, its = daset_solve_dual(Hs, K, ws, tol, cap)  # = daset_solve_z, by halves
    gcode = daset_primal_z(Ms, Ps, gt, z, ws, tol, xi, lam, gcode, False, False)
    return _after_exact(x, fb, ib, st, wf, out, info, gcode, its)


@njit_fast
def resume_rescue(x: np.ndarray, r: np.ndarray, fb: np.ndarray, ib: np.ndarray,
                  st: np.ndarray, wf: np.ndarray, wi: np.ndarray, out: np.ndarray,
                  info: np.ndarray) -> int:
    """After ``StepCode.RESCUE`` (same arguments, workspace untouched since): the whitened
    exact solve; returns ``DONE`` or ``DEFER``."""
    G, Hs, wv, gt, K, ws, tol, cap, xi, lam, gwf, gwi = _rescue_args(fb, ib, wf, wi)
    gcode, its, _, _ = daset_exact_solve(G, Hs, wv, gt, K, ws, tol, cap, xi, lam, gwf, gwi,
                                         False)
    if gcode != GI_OPTIMAL:
        return STEP_DEFER
    if ib[Dim.HILDRETH] == 0:
        info[InfoSlot.ITERATIONS] += its
    _unwhiten(fb, ib, wf)
    _exact_info(ib, info)
    return _commit(x, fb, ib, st, wf, out, info)

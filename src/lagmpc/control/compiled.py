"""The online step of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC` as one compiled call.

:class:`CompiledMPC` copies everything a step needs out of a built controller into two flat
buffers (floats and integers) and runs the whole step -- forming the feedback state and the
linear term, the bounds, the unconstrained solution and its feasibility test, warm-started
Hildreth sweeps (``method="hildreth"``) and the exact dual active-set method warm-started
from the previous active rows, the final projection onto the hard bounds and the memory
update -- in one ``numba.njit`` function with preallocated outputs. Gains are folded
offline: ``eta0 = -Omega^-1 Psi x + Omega^-1 W r`` and the scaled constraint slacks of
``eta0``.

When Hildreth does not converge within its sweep cap the kernel runs the same exact method
as the reference path's fallback (:class:`~lagmpc.qp.ExactSolver`); the other failure
policies (hold, clip, raise) are applied in Python, as in the reference path. The pure numpy
:meth:`LaguerreMPC.step` stays the reference; the tests
check that both give the same ``Delta u``.

numba is the ``fast`` extra. Why numba rather than a C extension: the kernel is ~200 lines of
loops over small dense arrays, numba compiles them at first use with no build step on the
user's machine, caches the machine code, and keeps one source language; the call overhead
(about 0.3 us with the two-buffer calling convention used here) is small next to the step.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from .._compile import HAVE_NUMBA, njit_fast
from .._validation import FloatArray
from ..constraints import project_move
from ..qp import QPStatus
from ..qp._gi import gi_solve as _gi
from ..qp._kernels import hildreth_sweeps as _run
from .laguerre_mpc import Fallback, LaguerreMPC, QPFailureError, StepResult

__all__ = ["HAVE_NUMBA", "CompiledMPC"]


# integer header layout
(_N, _M, _Q, _NETA, _NS, _NROWS, _NRAW, _NP, _NPH, _MAXSW, _FLAGS, _WARM, _PREVIEW,
 _O_C, _O_KX, _O_KR, _O_KDX, _O_Z0S, _O_MS, _O_TD, _O_HS, _O_PS, _O_L0, _O_BND, _O_TOL,
 _O_G, _O_RF, _O_MK, _O_CZ, _O_ORDER, _O_STARTS, _O_TDI, _O_TDP, _O_SIGN,
 _HEADER) = range(35)


@njit_fast
def _kernel(x: np.ndarray, r: np.ndarray, dxr: np.ndarray, use_dxr: int, fb: np.ndarray,
            ib: np.ndarray, st: np.ndarray, out: np.ndarray, info: np.ndarray) -> int:
    n, m, q = ib[_N], ib[_M], ib[_Q]
    n_eta, n_s, n_rows, n_raw, n_p = ib[_NETA], ib[_NS], ib[_NROWS], ib[_NRAW], ib[_NP]
    n_z = n_eta + n_s
    n_x = n + q
    C = fb[ib[_O_C]:ib[_O_C] + q * n].reshape((q, n))
    Kx = fb[ib[_O_KX]:ib[_O_KX] + n_eta * n_x].reshape((n_eta, n_x))
    L0 = fb[ib[_O_L0]:ib[_O_L0] + m * n_eta].reshape((m, n_eta))
    bnd = fb[ib[_O_BND]:ib[_O_BND] + 4 * m]
    tol_E = fb[ib[_O_TOL]]
    h_sum = fb[ib[_O_TOL] + 1]
    # state: x_prev (n), u_prev (m), lam (n_rows), has_prev (1)
    xprev = st[0:n]
    uprev = st[n:n + m]
    lam = st[n + m:n + m + n_rows]
    has_prev = st[n + m + n_rows] > 0.5
    # feedback state
    xa = np.empty(n_x)
    for i in range(n):
        xa[i] = x[i] - xprev[i] if has_prev else 0.0
    preview = ib[_PREVIEW] == 1
    for i in range(q):
        y = 0.0
        for j in range(n):
            y += C[i, j] * x[j]
        xa[n + i] = y if preview else y - r[i]
    # unconstrained solution z0 = [eta0; z0s]
    z0 = np.empty(n_z)
    for i in range(n_eta):
        v = 0.0
        for j in range(n_x):
            v -= Kx[i, j] * xa[j]
        z0[i] = v
    if preview:
        nr = ib[_NPH] * q
        Kr = fb[ib[_O_KR]:ib[_O_KR] + n_eta * nr].reshape((n_eta, nr))
        for i in range(n_eta):
            v = 0.0
            for j in range(nr):
                v += Kr[i, j] * r[j]
            z0[i] += v
        if use_dxr == 1:
            nd = ib[_NPH] * n
            Kd = fb[ib[_O_KDX]:ib[_O_KDX] + n_eta * nd].reshape((n_eta, nd))
            for i in range(n_eta):
                v = 0.0
                for j in range(nd):
                    v += Kd[i, j] * dxr[j]
                z0[i] += v
    for i in range(n_s):
        z0[n_eta + i] = fb[ib[_O_Z0S] + i]
    code = 0
    sweeps = 0
    n_active = 0
    info[3] = 0
    if n_rows > 0:
        Ms = fb[ib[_O_MS]:ib[_O_MS] + n_rows * n_z].reshape((n_rows, n_z))
        td = fb[ib[_O_TD]:]  # CSR values of the right-hand-side map T (scaled)
        tdi = ib[ib[_O_TDI]:]
        tdp = ib[ib[_O_TDP]:ib[_O_TDP] + n_raw + 1]
        Hs = fb[ib[_O_HS]:ib[_O_HS] + n_rows * n_rows].reshape((n_rows, n_rows))
        MK = fb[ib[_O_MK]:ib[_O_MK] + n_rows * n_x].reshape((n_rows, n_x))
        CZ = fb[ib[_O_CZ]:ib[_O_CZ] + n_rows]
        sign = ib[ib[_O_SIGN]:ib[_O_SIGN] + n_rows]  # 1 for the slacks' own s >= 0 rows
        order = ib[ib[_O_ORDER]:ib[_O_ORDER] + n_raw]
        starts = ib[ib[_O_STARTS]:ib[_O_STARTS] + n_rows]
        p = np.empty(n_p)
        p[0] = 1.0
        for i in range(m):
            p[1 + i] = uprev[i]
        for i in range(n):
            p[1 + m + i] = x[i]
            p[1 + m + n + i] = x[i] - xprev[i] if has_prev else 0.0
        K = np.empty(n_rows)
        gt = np.empty(n_rows)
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
            v = best
            if preview:
                for j in range(n_z):
                    v -= Ms[g, j] * z0[j]
            else:  # Ms z0 = -(Ms Kx) xa + Ms_s z0s, folded offline
                for j in range(n_x):
                    v += MK[g, j] * xa[j]
                v -= CZ[g]
            K[g] = v
        smin = np.inf
        for g in range(n_rows):
            if K[g] < smin:
                smin = K[g]
        if smin >= -tol_E:
            for g in range(n_rows):
                lam[g] = 0.0
        else:
            flags = ib[_FLAGS]  # bit 0: Hildreth first; bit 1: exact fallback in the kernel
            warm = ib[_WARM] == 1
            n_warm = 0
            warm_rows = np.empty(n_rows, dtype=np.int64)
            if warm:
                for g in range(n_rows):
                    if lam[g] > 0.0:
                        warm_rows[n_warm] = g
                        n_warm += 1
            else:
                for g in range(n_rows):
                    lam[g] = 0.0
            code = 1
            if flags & 1:
                s = np.empty(n_rows)
                for g in range(n_rows):
                    v = K[g]
                    for j in range(n_rows):
                        v += Hs[g, j] * lam[j]
                    s[g] = v
                code, sweeps = _run(Hs, K, s, lam, ib[_MAXSW], tol_E, h_sum)
            if code != 0:
                primary_failed = flags & 1
                if (flags & 1) and not (flags & 2):
                    info[0] = 1
                    info[1] = sweeps
                    return 1  # the caller applies the failure policy
                Gm = fb[ib[_O_G]:ib[_O_G] + n_rows * n_z].reshape((n_rows, n_z))
                Rf = fb[ib[_O_RF]:ib[_O_RF] + n_z * n_z].reshape((n_z, n_z))
                wv = np.empty(n_z)  # whitened linear term: w = -R z0
                wmax = 0.0
                for i in range(n_z):
                    v = 0.0
                    for j in range(i, n_z):
                        v -= Rf[i, j] * z0[j]
                    wv[i] = v
                    if abs(v) > wmax:
                        wmax = abs(v)
                gmax = 0.0
                for g in range(n_rows):
                    if abs(gt[g]) > gmax:
                        gmax = abs(gt[g])
                xi = np.empty(n_z)
                s0 = K.copy()  # slacks of the unconstrained solution
                gcode, its, _ = _gi(Gm, gt, wv, warm_rows, n_warm, 1e-12 * (1.0 + wmax + gmax),
                                    10 * (n_z + n_rows), xi, lam, Hs, s0)
                if gcode != 0:
                    info[0] = 1 if primary_failed else 2
                    info[1] = sweeps if primary_failed else its
                    return 2  # the exact method failed too
                if primary_failed:
                    info[3] = 1
                else:
                    sweeps = its
                for i in range(n_z - 1, -1, -1):  # z = R^-1 xi
                    v = xi[i]
                    for j in range(i + 1, n_z):
                        v -= Rf[i, j] * z0[j]
                    z0[i] = v / Rf[i, i]
                for g in range(n_rows):
                    if lam[g] > 0.0 and sign[g] == 0:
                        n_active += 1
                code = -1  # z0 already holds the solution
            if code == 0:  # Hildreth converged: z = z0 - Ps lam
                Ps = fb[ib[_O_PS]:ib[_O_PS] + n_z * n_rows].reshape((n_z, n_rows))
                for i in range(n_z):
                    v = 0.0
                    for g in range(n_rows):
                        v += Ps[i, g] * lam[g]
                    z0[i] -= v
                for g in range(n_rows):
                    if lam[g] > 0.0 and sign[g] == 0:
                        n_active += 1
    # out: u (m), du (m), z (n_z), clip (1)
    clip = 0.0
    for i in range(m):
        du = 0.0
        for j in range(n_eta):
            du += L0[i, j] * z0[j]
        lo = max(bnd[2 * m + i], bnd[i] - uprev[i])
        hi = min(bnd[3 * m + i], bnd[m + i] - uprev[i])
        dc = min(max(du, lo), hi)
        if abs(dc - du) > clip:
            clip = abs(dc - du)
        out[m + i] = dc
        out[i] = uprev[i] + dc
        uprev[i] = out[i]
    for i in range(n_z):
        out[2 * m + i] = z0[i]
    out[2 * m + n_z] = clip
    for i in range(n):
        xprev[i] = x[i]
    st[n + m + n_rows] = 1.0
    info[0] = 1 if info[3] == 1 else 0
    info[1] = sweeps
    info[2] = n_active
    return 0


class CompiledMPC:
    """A compiled copy of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC`'s online step.

    Parameters
    ----------
    mpc : LaguerreMPC
        A built controller. Its matrices are copied; its own memory is not used or changed.

    Notes
    -----
    :meth:`step_u` is the lean call (state in, input out, the returned array is reused);
    :meth:`step` returns a :class:`~lagmpc.control.laguerre_mpc.StepResult` like the reference path.
    Without numba the same kernel runs as (slow) Python, giving identical results.

    Examples
    --------
    >>> import numpy as np
    >>> from lagmpc import DiscreteModel, InputBounds, LaguerreMPC
    >>> from lagmpc.control.compiled import CompiledMPC
    >>> plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    >>> mpc = LaguerreMPC(plant, a=0.6, N=4, Np=30, R=0.1, input_bounds=InputBounds(
    ...     du_min=-0.2, du_max=0.2))
    >>> fast = CompiledMPC(mpc)
    >>> bool(np.allclose(fast.step_u(np.zeros(2), np.array([1.0])),
    ...                  mpc.step(np.zeros(2), np.array([1.0])).u))
    True
    """

    def __init__(self, mpc: LaguerreMPC) -> None:
        if not isinstance(mpc, LaguerreMPC):
            raise TypeError(f"Parameter mpc must be a LaguerreMPC, got {type(mpc).__name__}")
        self.mpc = mpc
        plant, pred, cons = mpc.plant, mpc.prediction, mpc.constraints
        n, m, q = plant.n_states, plant.n_inputs, plant.n_outputs
        n_eta, n_s, n_rows = pred.n_params, cons.n_slack, cons.n_rows
        Np = mpc.Np
        qp = mpc._qp
        # Folded gains eta0 = -Kx xa + Kr r + Kdx dx_r from the accurate factor R of Omega:
        # Kx = R^-1 (R^-T Psi), Kr = R^-1 (R^-T W) (see lagmpc.prediction, "Numerics").
        Rf = pred.Omega_factor

        def rinv(B: FloatArray) -> FloatArray:
            return scipy.linalg.solve_triangular(Rf, B.reshape(n_eta, -1))

        Kx = rinv(pred.Psi_w)
        n = plant.n_states
        if mpc.preview:
            Ww = pred.W_w  # (Np, n_eta, n_x)
            Kr = rinv(np.ascontiguousarray(Ww[:, :, n:].transpose(1, 0, 2)))
            Kdx = rinv(np.ascontiguousarray(Ww[:, :, :n].transpose(1, 0, 2)))
        else:
            Kr = Kdx = np.zeros((n_eta, 0))
        z0s = -cons.slack_linear / (2.0 * cons.slack_quadratic) if n_s else np.zeros(0)
        bounds = np.concatenate(mpc._bounds)
        parts: list[FloatArray] = [plant.C, Kx, Kr, Kdx, z0s]
        if n_rows:
            data = qp.primary.data
            hild = qp.primary
            if hasattr(hild, "tol_E"):
                tol_E = hild.tol_E
            else:  # the exact solver is primary: use Hildreth's default tolerance
                tol_E = mpc.solver.tol * np.sqrt(data.lam_min_E)
            group_of = np.empty(cons.T.shape[0], dtype=np.int64)
            for g, start in enumerate(cons.starts):
                end = cons.starts[g + 1] if g + 1 < n_rows else len(cons.order)
                group_of[cons.order[start:end]] = g
            Td = scipy.sparse.csr_matrix(cons.T * data.d[group_of][:, None])
            Td.eliminate_zeros()
            parts += [data.Ms, Td.data, data.Hs, data.Ps]
            h_sum = data.h_sum
            MK = data.Ms[:, :n_eta] @ Kx
            CZ = data.Ms[:, n_eta:] @ z0s if n_s else np.zeros(n_rows)
            tail = [data.G, data.R, MK, CZ]
            csr_ints = [Td.indices.astype(np.int64), Td.indptr.astype(np.int64)]
        else:
            tol_E, h_sum = 1.0, 0.0
            parts += [np.zeros(0)] * 4
            tail = [np.zeros(0)] * 4
            csr_ints = [np.zeros(0, np.int64), np.zeros(1, np.int64)]
        parts += [pred.moves[0], bounds, np.array([tol_E, h_sum]), *tail]
        offsets = np.cumsum([0] + [p.size for p in parts])
        self._fb = np.concatenate([np.ascontiguousarray(p, dtype=float).ravel() for p in parts])
        n_raw = cons.T.shape[0] if n_rows else 0
        n_p = cons.T.shape[1] if n_rows else 1 + m + 2 * n
        solver = mpc.solver
        flags = (1 if solver.method == "hildreth" else 0) | (
            2 if solver.on_failure == "exact" else 0)
        header = [n, m, q, n_eta, n_s, n_rows, n_raw, n_p, Np, solver.max_sweeps,
                  flags, int(solver.warm_start), int(mpc.preview),
                  *offsets[:16].tolist(), 0, 0, 0, 0, 0]
        ib = np.array(header, dtype=np.int64)
        orders = ([cons.order.astype(np.int64), cons.starts.astype(np.int64)] if n_rows
                  else [np.zeros(0, np.int64), np.zeros(0, np.int64)])
        ints = [*orders, *csr_ints, cons.sign_rows.astype(np.int64)]
        pos = np.cumsum([len(ib)] + [len(a) for a in ints])
        ib[_O_ORDER], ib[_O_STARTS], ib[_O_TDI], ib[_O_TDP], ib[_O_SIGN] = pos[:5]
        self._ib = np.concatenate([ib, *ints])
        self._n, self._m, self._q, self._n_eta, self._n_s = n, m, q, n_eta, n_s
        self._n_rows = n_rows
        self._st = np.zeros(n + m + n_rows + 1)
        self._out = np.zeros(2 * m + n_eta + n_s + 1)
        self._info = np.zeros(4, dtype=np.int64)
        self._empty = np.zeros(0)
        self._u = self._out[:m]
        self._policy: tuple[QPStatus, Fallback] | None = None
        self.reset()

    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past, as :meth:`LaguerreMPC.reset`."""
        n, m = self._n, self._m
        self._st[:] = 0.0
        if u_prev is not None:
            self._st[n:n + m] = np.asarray(u_prev, dtype=float)
        if x_prev is not None:
            self._st[:n] = np.asarray(x_prev, dtype=float)
            self._st[-1] = 1.0

    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, shape (n_u,)."""
        return self._st[self._n:self._n + self._m].copy()

    @property
    def preview(self) -> bool:
        """Whether the controller takes future references."""
        return self.mpc.preview

    @property
    def Np(self) -> int:
        """Prediction horizon."""
        return self.mpc.Np

    @property
    def plant(self) -> Any:
        """The controller's plant model."""
        return self.mpc.plant

    def step_u(self, x: FloatArray, r: FloatArray, dx_ref: FloatArray | None = None
               ) -> FloatArray:
        """One step: plant state ``x`` (n,) and references -> the input ``u`` (n_u,).

        ``r`` is ``r(k)`` (q,) in set-point mode or ``r(k+1..k+Np)`` (Np, q) in preview mode.
        Arrays must be C-contiguous float64; shapes are not re-validated here (use
        :meth:`step` for a checked call). The returned array is overwritten by the next call.
        """
        if r.ndim != 1:
            r = r.reshape(-1)
        if dx_ref is None:
            code = _kernel(x, r, self._empty, 0, self._fb, self._ib, self._st, self._out,
                           self._info)
        else:
            code = _kernel(x, r, dx_ref.reshape(-1), 1, self._fb, self._ib, self._st,
                           self._out, self._info)
        if code != 0:
            self._finish_policy(x, r, dx_ref, code)
        else:
            self._policy = None
        return self._u

    @property
    def last_status(self) -> QPStatus:
        """Status of the primary solver in the last step."""
        if self._policy is not None:
            return self._policy[0]
        return QPStatus.ITERATION_LIMIT if self._info[0] == 1 else QPStatus.OPTIMAL

    @property
    def last_fallback(self) -> Fallback:
        """Fallback used in the last step."""
        if self._policy is not None:
            return self._policy[1]
        return Fallback.EXACT if self._info[3] == 1 else Fallback.NONE

    def _finish_policy(self, x: FloatArray, r: FloatArray, dx_ref: FloatArray | None,
                       code: int) -> None:
        """The kernel's solvers failed (code 1: Hildreth hit its cap and the policy is not
        "exact"; code 2: the exact method failed): apply the controller's failure policy."""
        mpc = self.mpc
        n, m, n_eta, n_rows = self._n, self._m, self._n_eta, self._n_rows
        st = self._st
        xprev = st[:n].copy() if st[-1] > 0.5 else x
        uprev = st[n:n + m].copy()
        y = mpc.plant.C @ x
        xa = np.concatenate([x - xprev, y if mpc.preview else y - r[:self._q]])
        g = mpc.prediction.Psi_w @ xa
        if mpc.preview:
            g = g - mpc._Wy_w @ r
            if dx_ref is not None:
                g = g - mpc._Wdx_w @ np.asarray(dx_ref, dtype=float).reshape(-1)
        qp = mpc._qp
        w = np.concatenate([np.sqrt(2.0) * g, mpc._w_slack])
        p = np.concatenate([[1.0], uprev, x, x - xprev])
        gamma = mpc.constraints.rhs(p)
        fallback = Fallback.NONE
        policy = mpc.solver.on_failure
        hildreth = mpc.solver.method == "hildreth"
        status = QPStatus.ITERATION_LIMIT if hildreth else QPStatus.NUMERICAL_ERROR
        if code == 2 and not hildreth:  # the primary (exact) solver itself failed: ask why
            status = qp.exact.solve(None, gamma, w=w).status
        if policy == "raise":
            raise QPFailureError(
                f"QP solver returned {status.value} (compiled path)")
        z = None
        if policy == "exact":  # code 2: the in-kernel exact method failed -> hold
            fallback = Fallback.HOLD
        elif policy == "clip":
            fallback = Fallback.CLIP
            data = qp.exact.data
            z0 = -scipy.linalg.solve_triangular(data.R, w)
            z = z0 - data.Ps @ st[n + m:n + m + n_rows]
        else:
            fallback = Fallback.HOLD
        if z is None:
            st[n + m:n + m + n_rows] = 0.0
            z = np.zeros(n_eta + self._n_s)
            du = np.zeros(m)
        else:
            du = mpc.prediction.moves[0] @ z[:n_eta]
        dc, clip = project_move(du, uprev, mpc._bounds)
        out = self._out
        out[m:2 * m] = dc
        out[:m] = uprev + dc
        out[2 * m:2 * m + z.size] = z
        out[-1] = clip
        st[n:n + m] = out[:m]
        st[:n] = x
        st[-1] = 1.0
        self._info[2] = int(np.count_nonzero((st[n + m:n + m + n_rows] > 0) & mpc._real_rows))
        self._policy = (status, fallback)

    def step(self, x: Any, r: Any, *, dx_ref: Any = None) -> StepResult:
        """A validated step returning a :class:`~lagmpc.control.laguerre_mpc.StepResult`.

        ``max_violation`` is not computed on this path and is reported as NaN; the applied
        input is projected onto the hard bounds as on the reference path.
        """
        t0 = time.perf_counter()
        x, r_arr, dx = self.mpc._check_step_args(x, r, dx_ref)
        u = self.step_u(x, np.ascontiguousarray(r_arr), dx).copy()
        m, n_eta = self._m, self._n_eta
        out = self._out
        z = out[2 * m:2 * m + n_eta + self._n_s]
        return StepResult(u, out[m:2 * m].copy(), z[:n_eta].copy(), z[n_eta:].copy(),
                          self.last_status, self.last_fallback, int(self._info[1]),
                          int(self._info[2]), float("nan"), float(out[-1]),
                          time.perf_counter() - t0)

"""The QP solvers users would pick instead, given the same lean glue our compiled step has.

Every peer receives the QP of one control step formed with the *same precomputed linear maps*
the compiled step uses, folded offline so that forming costs two matrix-vector products into
preallocated arrays and one ``minimum.reduceat``:

* ``w = Aw @ [x; x_prev; r]`` (the whitened linear term, slack part constant),
* ``gamma = min over merged rows of (Tp @ [1; u_prev; x; x_prev])``.

Peers that take the textbook QP (``H = 2 Omega``) get ``F = R^T w`` by one more product;
those given our whitened QP get ``w`` and the scaled rows directly. Each entry is a callable
``k -> eta`` with optional ``iters``, ``internal`` (the solver's own reported solve time, s)
and ``failed`` attributes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from lagmpc import OnlineQP

Solver = Callable[[int], np.ndarray]


class LeanMaps:
    """Folded maps from the recorded ``(x, x_prev, u_prev, r)`` to ``w``, ``F`` and ``gamma``."""

    def __init__(self, qp: OnlineQP, rec: Any, *, scaled: bool) -> None:
        n, q = qp.n, qp.q
        P1, P2 = qp.Psi_w[:, :n], qp.Psi_w[:, n:]
        s2 = np.sqrt(2.0)
        third = -qp.Wr_w if qp.preview else -P2
        self.Aw = np.ascontiguousarray(s2 * np.hstack([P1 + P2 @ qp.C, -P1, third]))
        self.rec, self.qp, self.n_eta = rec, qp, qp.n_eta
        self.v = np.zeros(2 * n + (qp.Np * q if qp.preview else q))
        self.w = np.concatenate([np.zeros(qp.n_eta), qp.w_slack])
        self.F = np.zeros(qp.n_z)
        R = qp.factor
        self.AF = np.ascontiguousarray(R.T[:, :qp.n_eta] @ self.Aw)
        self.Fc = R.T[:, qp.n_eta:] @ qp.w_slack
        cons = qp.constraints
        if cons.n_rows:
            T = cons.T  # acting on p = [1; u_prev; x; x - x_prev]
            m = qp.n_u
            T1 = np.hstack([T[:, :1 + m], T[:, 1 + m:1 + m + n] + T[:, 1 + m + n:],
                            -T[:, 1 + m + n:]])
            T1 = T1[cons.order]
            if scaled:
                group = np.repeat(np.arange(cons.n_rows),
                                  np.diff(np.append(cons.starts, len(cons.order))))
                T1 = T1 * qp.data.d[group][:, None]
            self.Tp = np.ascontiguousarray(T1)
            self.graw = np.zeros(T1.shape[0])
            self.starts = np.asarray(cons.starts)
        self.p = np.zeros(1 + qp.n_u + 2 * n)
        self.p[0] = 1.0
        self.gamma = np.zeros(cons.n_rows)

    def linear(self, k: int) -> np.ndarray:
        """Whitened linear term of step ``k`` (the array is reused)."""
        rec, v, n = self.rec, self.v, self.qp.n
        v[:n] = rec.X[k]
        v[n:2 * n] = rec.Xp[k]
        v[2 * n:] = rec.R[k].ravel()
        np.dot(self.Aw, v, out=self.w[:self.n_eta])
        return self.w

    def textbook(self, k: int) -> np.ndarray:
        """``F = R^T w`` of step ``k`` for solvers given ``H = 2 Omega`` (reused)."""
        rec, v, n = self.rec, self.v, self.qp.n
        v[:n] = rec.X[k]
        v[n:2 * n] = rec.Xp[k]
        v[2 * n:] = rec.R[k].ravel()
        np.dot(self.AF, v, out=self.F)
        self.F += self.Fc
        return self.F

    def rhs(self, k: int) -> np.ndarray:
        """Right-hand sides of step ``k`` (scaled when built with ``scaled=True``)."""
        rec, p, n, m = self.rec, self.p, self.qp.n, self.qp.n_u
        p[1:1 + m] = rec.Up[k]
        p[1 + m:1 + m + n] = rec.X[k]
        p[1 + m + n:] = rec.Xp[k]
        np.dot(self.Tp, p, out=self.graw)
        np.minimum.reduceat(self.graw, self.starts, out=self.gamma)
        return self.gamma


def _tag(f: Any) -> Any:
    f.iters, f.internal, f.failed = [], [], False
    return f


def peer_solvers(qp: OnlineQP, rec: Any) -> dict[str, Solver]:
    """The installed peers, each set up once for this QP."""
    out: dict[str, Solver] = {}
    n_eta = qp.n_eta
    d = qp.data
    Rinv_top = np.ascontiguousarray(
        scipy.linalg.solve_triangular(qp.factor, np.eye(qp.n_z))[:n_eta])
    M = qp.constraints.M
    raw = LeanMaps(qp, rec, scaled=False)
    try:
        import daqp

        out["daqp-whitened"] = _daqp_whitened(daqp, qp, rec, Rinv_top)

        E = qp.factor.T @ qp.factor
        model = daqp.Model()
        model.setup(np.array(E, order="C"), raw.textbook(0).copy(), np.array(M, order="C"),
                    raw.rhs(0).copy(), np.full(qp.n_rows, -1e30))

        @_tag
        def daqp_textbook(k: int) -> np.ndarray:
            model.update(f=raw.textbook(k), bupper=raw.rhs(k))
            x, _, flag, info = model.solve()
            daqp_textbook.iters.append(info["iterations"])
            daqp_textbook.internal.append(info["solve_time"])
            daqp_textbook.failed = flag != 1
            return np.asarray(x)[:n_eta]

        out["daqp"] = daqp_textbook
    except ImportError:
        pass
    try:
        import quadprog

        R_inv = np.ascontiguousarray(d.R_inv)  # quadprog's 'factorized' form of E
        MT = np.ascontiguousarray(-M.T)

        @_tag
        def quadprog_solve(k: int) -> np.ndarray:
            quadprog_solve.failed = False
            try:
                sol = quadprog.solve_qp(R_inv, -raw.textbook(k), MT, -raw.rhs(k), 0, True)
            except ValueError:  # "constraints are inconsistent"
                quadprog_solve.failed = True
                return np.full(n_eta, np.nan)
            quadprog_solve.iters.append(sol[3][0])
            return sol[0][:n_eta]

        out["quadprog"] = quadprog_solve
    except ImportError:
        pass
    try:
        import osqp

        E = qp.factor.T @ qp.factor
        solver = osqp.OSQP()
        solver.setup(P=scipy.sparse.triu(scipy.sparse.csc_matrix(E), format="csc"),
                     q=raw.textbook(0).copy(), A=scipy.sparse.csc_matrix(M),
                     l=np.full(qp.n_rows, -np.inf), u=raw.rhs(0).copy(), verbose=False,
                     warm_starting=True)

        @_tag
        def osqp_solve(k: int) -> np.ndarray:
            solver.update(q=raw.textbook(k), u=raw.rhs(k))
            res = solver.solve(raise_error=False)
            osqp_solve.iters.append(res.info.iter)
            osqp_solve.internal.append(res.info.solve_time)
            osqp_solve.failed = res.info.status_val not in (1, 2)  # solved (inaccurate)
            return np.asarray(res.x)[:n_eta]

        out["osqp"] = osqp_solve
    except ImportError:
        pass
    return out


def _daqp_whitened(daqp: Any, qp: OnlineQP, rec: Any, to_eta: np.ndarray | None) -> Solver:
    """DAQP on our whitened QP (identity Hessian, unit rows); ``eta = to_eta @ xi``, or NaN
    (no error reported) when ``to_eta`` is None."""
    white = LeanMaps(qp, rec, scaled=True)
    model = daqp.Model()
    model.setup(np.eye(qp.n_z), white.linear(0).copy(), np.array(qp.data.G, order="C"),
                white.rhs(0).copy(), np.full(qp.n_rows, -1e30))

    @_tag
    def solve(k: int) -> np.ndarray:
        model.update(f=white.linear(k), bupper=white.rhs(k))
        xi, _, flag, info = model.solve()
        solve.iters.append(info["iterations"])
        solve.internal.append(info["solve_time"])
        solve.failed = flag != 1
        return np.full(1, np.nan) if to_eta is None else to_eta @ np.asarray(xi)

    return solve


def classical_daqp(qp: OnlineQP, rec: Any) -> Solver | None:
    """DAQP on the whitened QP of a classical DMPC (what a user without Laguerre functions
    would build: the same horizon with free moves, accurately factored)."""
    try:
        import daqp
    except ImportError:
        return None
    return _daqp_whitened(daqp, qp, rec, None)

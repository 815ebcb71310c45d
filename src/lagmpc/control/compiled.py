"""The online step of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC` as one compiled call.

:class:`CompiledMPC` reads a built controller's :class:`~lagmpc.control.online.OnlineQP`
through its public attributes, folds the gains offline (``eta0 = -Kx x + Kr r`` from the
accurate factor of ``Omega``, and the scaled constraint slacks of ``eta0``), packs them into
the named kernel layout of :mod:`lagmpc.control._kernel` and runs the whole step -- feedback
state, linear term, bounds, unconstrained solution and its feasibility test, warm-started
Hildreth sweeps or the active-set method, the projection onto the hard bounds and the memory
update -- in one numba call with a workspace allocated once.

When the kernel cannot finish a step (a failure policy other than the active-set fallback, or
the active-set method failing) it leaves the state untouched and the step is recomputed by
:meth:`OnlineQP.step <lagmpc.control.online.OnlineQP.step>`, the reference definition; the
tests check that both paths give the same ``Delta u`` on recorded closed-loop states.

numba is the ``fast`` extra. Why numba rather than a C extension: the kernels are loops over
small dense arrays, numba compiles them at first use with no build step on the user's machine
and caches the machine code; without numba the same kernels run as plain (slow) Python.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse

from .._compile import HAVE_NUMBA
from .._validation import FloatArray, as_float_array
from ..qp import QPStatus
from ..qp._daset import workspace_sizes as daset_sizes
from . import _kernel as kn
from .laguerre_mpc import LaguerreMPC
from .online import OVERFLOW_MESSAGE, OnlineQP
from .types import ControllerState, Fallback, Method, OnFailure, StepResult

__all__ = ["HAVE_NUMBA", "CompiledMPC", "KernelData", "kernel_data", "pack", "unpack"]


class KernelData(NamedTuple):
    """The named arrays of the compiled step (see :class:`lagmpc.control._kernel.FSlot`)."""

    dims: np.ndarray  # (Dim.COUNT,) int64
    C: FloatArray
    Kx: FloatArray
    Kr: FloatArray
    z0s: FloatArray
    Ms: FloatArray
    Td: FloatArray
    Hs: FloatArray
    Ps: FloatArray
    G: FloatArray
    Rf: FloatArray
    MK: FloatArray
    CZ: FloatArray
    L0: FloatArray
    bounds: FloatArray
    scalars: FloatArray
    order: np.ndarray
    starts: np.ndarray
    tdi: np.ndarray
    tdp: np.ndarray
    slack_rows: np.ndarray


_FLOAT_FIELDS = tuple(s.name for s in kn.FSlot if s is not kn.FSlot.COUNT)
_INT_FIELDS = tuple(s.name for s in kn.ISlot if s is not kn.ISlot.COUNT)
_NAME = {"C": "C", "KX": "Kx", "KR": "Kr", "Z0S": "z0s", "MS": "Ms", "TD": "Td", "HS": "Hs",
         "PS": "Ps", "G": "G", "RF": "Rf", "MK": "MK", "CZ": "CZ", "L0": "L0",
         "BOUNDS": "bounds", "SCALARS": "scalars", "ORDER": "order", "STARTS": "starts",
         "TDI": "tdi", "TDP": "tdp", "SLACK_ROWS": "slack_rows"}


def kernel_data(qp: OnlineQP) -> KernelData:
    """Fold and gather everything the kernel needs from an :class:`OnlineQP`."""
    n, m, q, n_eta, n_s = qp.n, qp.n_u, qp.q, qp.n_eta, qp.n_slack
    n_rows = qp.n_rows
    Rf = qp.factor[:n_eta, :n_eta] / np.sqrt(2.0)  # the factor of Omega

    def rinv(B: FloatArray) -> FloatArray:
        return scipy.linalg.solve_triangular(Rf, B.reshape(n_eta, -1))

    Kx = rinv(qp.Psi_w)
    Kr = rinv(qp.Wr_w) if qp.preview else np.zeros((n_eta, 0))
    cons = qp.constraints
    z0s = -cons.slack_linear / (2.0 * cons.slack_quadratic) if n_s else np.zeros(0)
    d = qp.data
    f0 = np.zeros(0)
    i0 = np.zeros(0, np.int64)
    if d is not None:
        group_of = np.empty(cons.T.shape[0], dtype=np.int64)
        for g, start in enumerate(cons.starts):
            end = cons.starts[g + 1] if g + 1 < n_rows else len(cons.order)
            group_of[cons.order[start:end]] = g
        Td = scipy.sparse.csr_matrix(cons.T * d.d[group_of][:, None])
        Td.eliminate_zeros()
        rows = {"Ms": d.Ms, "Td": Td.data, "Hs": d.Hs, "Ps": d.Ps, "G": d.G, "Rf": d.R,
                "MK": d.Ms[:, :n_eta] @ Kx,
                "CZ": d.Ms[:, n_eta:] @ z0s if n_s else np.zeros(n_rows),
                "order": cons.order, "starts": cons.starts, "tdi": Td.indices,
                "tdp": Td.indptr}
        scalars = np.array([qp.tol_E, d.h_sum])
        n_raw, n_p = cons.T.shape
    else:
        rows = dict.fromkeys(("Ms", "Td", "Hs", "Ps", "G", "Rf", "MK", "CZ"), f0)
        rows.update(order=i0, starts=i0, tdi=i0, tdp=np.zeros(1, np.int64))
        scalars = np.array([1.0, 0.0])
        n_raw, n_p = 0, 1 + m + 2 * n
    s = qp.settings
    dims = np.zeros(int(kn.Dim.COUNT), np.int64)
    for key, val in ((kn.Dim.N, n), (kn.Dim.M, m), (kn.Dim.Q, q), (kn.Dim.NETA, n_eta),
                     (kn.Dim.NS, n_s), (kn.Dim.NROWS, n_rows), (kn.Dim.NRAW, n_raw),
                     (kn.Dim.NP, n_p), (kn.Dim.NR, Kr.shape[1]),
                     (kn.Dim.MAX_SWEEPS, s.max_sweeps),
                     (kn.Dim.HILDRETH, int(s.method is Method.HILDRETH)),
                     (kn.Dim.WARM, int(s.warm_start)), (kn.Dim.PREVIEW, int(qp.preview)),
                     (kn.Dim.ACTIVE_SET_FALLBACK, int(s.on_failure is OnFailure.ACTIVE_SET))):
        dims[key] = val
    b = qp.bounds
    return KernelData(
        dims=dims, C=np.asarray(qp.C, float), Kx=Kx, Kr=Kr, z0s=z0s,
        L0=np.asarray(qp.L0, float), bounds=np.concatenate([b.u_min, b.u_max, b.du_min,
                                                            b.du_max]),
        scalars=scalars, slack_rows=cons.slack_rows.astype(np.int64),
        **{k: np.asarray(v, np.int64 if k in ("order", "starts", "tdi", "tdp") else float)
           for k, v in rows.items()})


def pack(data: KernelData) -> tuple[FloatArray, np.ndarray]:
    """The flat buffers ``(fb, ib)`` of the kernel layout."""
    floats = [np.ascontiguousarray(getattr(data, _NAME[f]), float).ravel()
              for f in _FLOAT_FIELDS]
    ints = [np.ascontiguousarray(getattr(data, _NAME[f]), np.int64).ravel()
            for f in _INT_FIELDS]
    f_off = np.cumsum([0] + [a.size for a in floats])
    i_off = kn.HEADER + np.cumsum([0] + [a.size for a in ints])
    ib = np.concatenate([data.dims, f_off, i_off, *ints]).astype(np.int64)
    return np.concatenate(floats), ib


def unpack(fb: FloatArray, ib: np.ndarray) -> KernelData:
    """Read :class:`KernelData` back from the buffers (shapes from the sizes in ``ib``)."""
    D = kn.Dim
    n, m, q, n_eta, n_s, n_rows = (int(ib[k]) for k in (D.N, D.M, D.Q, D.NETA, D.NS, D.NROWS))
    n_z, n_x, nr = n_eta + n_s, n + q, int(ib[D.NR])
    has = n_rows > 0
    shapes = {"C": (q, n), "Kx": (n_eta, n_x), "Kr": (n_eta, nr), "z0s": (n_s,),
              "Ms": (n_rows, n_z) if has else (0,), "Td": (-1,),
              "Hs": (n_rows, n_rows) if has else (0,), "Ps": (n_z, n_rows) if has else (0,),
              "G": (n_rows, n_z) if has else (0,), "Rf": (n_z, n_z) if has else (0,),
              "MK": (n_rows, n_x) if has else (0,), "CZ": (n_rows,) if has else (0,),
              "L0": (m, n_eta), "bounds": (4 * m,), "scalars": (2,)}
    out: dict[str, Any] = {"dims": ib[:int(D.COUNT)].copy()}
    for k, f in enumerate(_FLOAT_FIELDS):
        a = fb[ib[kn.F_BASE + k]:ib[kn.F_BASE + k + 1]]
        out[_NAME[f]] = a.reshape(shapes[_NAME[f]]).copy()
    for k, f in enumerate(_INT_FIELDS):
        out[_NAME[f]] = ib[ib[kn.I_BASE + k]:ib[kn.I_BASE + k + 1]].copy()
    return KernelData(**out)


def workspace_sizes(dims: np.ndarray) -> tuple[int, int]:
    """Lengths of the float and integer workspaces of :func:`lagmpc.control._kernel.step`."""
    D = kn.Dim
    n_x = int(dims[D.N] + dims[D.Q])
    n_z = int(dims[D.NETA] + dims[D.NS])
    n_rows = int(dims[D.NROWS])
    # the exact solver's buffers, then the warm-started solver's workspace, which persists
    # between steps (its working set and factor are the warm start)
    df, di = daset_sizes(n_z, n_rows)
    nf = (n_x + n_z + int(dims[D.NP]) + 5 * n_rows + 2 * n_z + (2 * n_z * n_z + 4 * n_z + 1)
          + df)
    return nf, n_rows + n_z + 1 + n_rows + di


class CompiledMPC:
    """A compiled copy of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC`'s online step.

    Parameters
    ----------
    mpc : LaguerreMPC
        A built controller. Its online QP is shared (immutable); its memory is not used.

    Notes
    -----
    :meth:`step_u` is the lean call: state in, input out; it checks nothing and the returned
    array is overwritten by the next call. :meth:`step` validates its arguments and returns
    a :class:`~lagmpc.control.types.StepResult` like the reference path (``max_violation``
    is ``None``: not computed here). Without numba the same kernels run as (slow) Python,
    giving identical results.

    Examples
    --------
    >>> import numpy as np
    >>> from lagmpc import CompiledMPC, DiscreteModel, InputBounds, LaguerreMPC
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
        self.qp: OnlineQP = mpc.qp
        qp = self.qp
        self.data = kernel_data(qp)
        self._fb, self._ib = pack(self.data)
        nf, ni = workspace_sizes(self.data.dims)
        self._wf = np.zeros(nf)
        self._wi = np.zeros(ni, np.int64)
        n, m, n_rows = qp.n, qp.n_u, qp.n_rows
        self._st = np.zeros(n + m + n_rows + 1)
        self._row_scale = qp.data.d.copy() if qp.data is not None else np.ones(0)
        self._out = np.zeros(2 * m + qp.n_z + 1)
        self._info = np.zeros(4, dtype=np.int64)
        self._u = self._out[:m]
        self._m, self._n_eta, self._n_z = m, qp.n_eta, qp.n_z
        self._x_shape = (n,)
        self._r_shape = (qp.Np, qp.q) if qp.preview else (qp.q,)
        self._deferred: StepResult | None = None
        self.reset()

    # ------------------------------------------------------------------ state
    @property
    def plant(self) -> Any:
        """The controller's plant model."""
        return self.mpc.plant

    @property
    def preview(self) -> bool:
        """Whether the controller takes the reference window ``r(k+1..k+Np)``."""
        return self.qp.preview

    @property
    def Np(self) -> int:
        """Prediction horizon."""
        return self.qp.Np

    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, shape (n_u,)."""
        n = self.qp.n
        return self._st[n:n + self.qp.n_u].copy()

    def get_state(self) -> ControllerState:
        """A copy of the controller's memory."""
        qp, st = self.qp, self._st
        n, m = qp.n, qp.n_u
        x_prev = st[:n].copy() if st[-1] > 0.5 else None
        # the kernel keeps the multipliers of the scaled rows; the state holds them in the
        # units of the reference path (rows of M as built)
        return ControllerState(st[n:n + m].copy(), x_prev,
                               st[n + m:n + m + qp.n_rows] * self._row_scale)

    def set_state(self, state: ControllerState) -> None:
        """Restore a memory (validated with the reference controller's rules)."""
        new = self.qp.validated_state(state)
        self._write_state(new.u_prev, new.x_prev, new.multipliers)

    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past, as :meth:`LaguerreMPC.reset` (same validation)."""
        new = self.qp.check_state(u_prev, x_prev)
        self._write_state(new.u_prev, new.x_prev, new.multipliers)

    def _write_state(self, u_prev: FloatArray, x_prev: FloatArray | None,
                     lam: FloatArray) -> None:
        qp, st = self.qp, self._st
        n, m = qp.n, qp.n_u
        st[:] = 0.0
        self._wf[:] = 0.0  # an all-zero workspace: the warm-started solver starts cold
        self._wi[:] = 0
        st[n:n + m] = u_prev
        st[n + m:n + m + qp.n_rows] = lam / self._row_scale
        if x_prev is not None:
            st[:n] = x_prev
            st[-1] = 1.0
        self._deferred = None

    # ------------------------------------------------------------------ online
    def step_u(self, x: FloatArray, r: FloatArray) -> FloatArray:
        """One step: plant state ``x`` (n,) and references -> the input ``u`` (n_u,).

        ``r`` is ``r(k)`` (q,) in set-point mode or ``r(k+1..k+Np)`` (Np, q) in preview mode.
        Arrays must be C-contiguous float64 of the right shapes; only their finiteness is
        checked (in the kernel; a ``ValueError`` otherwise). Use :meth:`step` for a checked
        call. The returned array is overwritten by the next call.
        """
        if r.ndim != 1:
            r = r.reshape(-1)
        code = kn.step(x, r, self._fb, self._ib, self._st, self._wf, self._wi, self._out,
                       self._info)
        if code == kn.STEP_DONE:
            self._deferred = None
        elif code == kn.STEP_DEFER:
            self._defer(x, r)
        elif code == kn.STEP_OVERFLOW:
            raise ValueError(OVERFLOW_MESSAGE)
        else:
            name = "x" if code == kn.STEP_BAD_X else "r"
            raise ValueError(f"Parameter {name} contains NaN or inf")
        return self._u

    def _defer(self, x: FloatArray, r: FloatArray) -> None:
        """Run the reference step from the kernel's (unchanged) state and copy it back."""
        qp = self.qp
        state = self.get_state()
        res = qp.step(x, r.reshape(qp.Np, qp.q) if qp.preview else r, state)
        self._write_state(state.u_prev, state.x_prev, state.multipliers)
        m = qp.n_u
        out = self._out
        out[:m] = res.u
        out[m:2 * m] = res.du
        out[2 * m:2 * m + qp.n_eta] = res.eta
        out[2 * m + qp.n_eta:2 * m + qp.n_z] = res.slack
        out[-1] = res.clip_correction
        self._deferred = res

    @property
    def last_status(self) -> QPStatus:
        """Status of the primary solver in the last step."""
        if self._deferred is not None:
            return self._deferred.status
        return (QPStatus.OPTIMAL if self._info[0] == kn.STATUS_OPTIMAL
                else QPStatus.ITERATION_LIMIT)

    @property
    def last_fallback(self) -> Fallback:
        """Fallback used in the last step."""
        if self._deferred is not None:
            return self._deferred.fallback
        return Fallback.ACTIVE_SET if self._info[3] == kn.FALLBACK_ACTIVE_SET else Fallback.NONE

    @property
    def last_iterations(self) -> int:
        """Primary solver's iterations in the last step."""
        return self._deferred.iterations if self._deferred is not None else int(self._info[1])

    @property
    def last_n_active(self) -> int:
        """Active rows (without the slacks' sign rows) in the last step."""
        return self._deferred.n_active if self._deferred is not None else int(self._info[2])

    @property
    def last_eta(self) -> FloatArray:
        """Laguerre coefficients of the last step (a view, overwritten by the next call)."""
        m = self.qp.n_u
        return self._out[2 * m:2 * m + self.qp.n_eta]

    def step(self, x: Any, r: Any) -> StepResult:
        """A validated step returning a :class:`~lagmpc.control.types.StepResult`.

        Shapes and types are checked here (cheaply when ``x`` and ``r`` already are
        C-contiguous float64 arrays), finiteness in the kernel; ``max_violation`` is
        ``None`` (not computed on this path).
        """
        t0 = time.perf_counter()
        if not (type(x) is np.ndarray and x.dtype is _F64 and x.shape == self._x_shape):
            x = np.ascontiguousarray(as_float_array("x", x, shape=self._x_shape))
        if not (type(r) is np.ndarray and r.dtype is _F64 and r.shape == self._r_shape):
            r = np.ascontiguousarray(self.mpc.check_step_args(x, r)[1])
        self.step_u(x, r)
        buf = self._out.copy()
        m, n_eta, n_z = self._m, self._n_eta, self._n_z
        if self._deferred is None:
            info = self._info
            status = _STATUS[info[0]]
            fallback = _FALLBACK[info[3]]
            iterations, n_active = int(info[1]), int(info[2])
        else:
            d = self._deferred
            status, fallback, iterations, n_active = d.status, d.fallback, d.iterations, d.n_active
        return tuple.__new__(StepResult, (  # positional: the fields of StepResult, in order
            buf[:m], buf[m:2 * m], buf[2 * m:2 * m + n_eta], buf[2 * m + n_eta:2 * m + n_z],
            status, fallback, iterations, n_active, None, float(buf[-1]),
            time.perf_counter() - t0))


_F64 = np.dtype(np.float64)
_STATUS = (QPStatus.OPTIMAL, QPStatus.ITERATION_LIMIT)
_FALLBACK = (Fallback.NONE, Fallback.ACTIVE_SET)

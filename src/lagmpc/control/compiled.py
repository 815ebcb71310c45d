"""The online step of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC` as one compiled call.

:class:`CompiledMPC` reads a built controller's :class:`~lagmpc.control.online.OnlineQP`
through its public attributes, folds the gains offline (``eta0 = -Kx x + Kr r`` from the
accurate factor of ``Omega``, and the scaled constraint slacks of ``eta0``), packs them into
the named kernel layout of :mod:`lagmpc.control._kernel` and runs the whole step -- feedback
state, linear term, bounds, unconstrained solution and its feasibility test, warm-started
Hildreth sweeps or the active-set method, the projection onto the hard bounds and the memory
update -- in one numba call with a workspace allocated once (a second call only on a step
whose primary solver fails: the fallback's kernel, compiled at its first use).

When the kernels cannot finish a step (a failure policy other than the active-set fallback,
or the active-set method failing) they leave the state untouched and the step is recomputed
by :meth:`OnlineQP.step <lagmpc.control.online.OnlineQP.step>`, the reference definition; the
tests check that both paths give the same ``Delta u`` on recorded closed-loop states.

numba is the ``fast`` extra. Why numba rather than a C extension: the kernels are loops over
small dense arrays, numba compiles them at first use with no build step on the user's machine
and caches the machine code; without numba the same kernels run as plain (slow) Python. The
constructor compiles (or loads from numba's cache) the kernel of the design's primary solver;
:func:`lagmpc.jit.compile_notices` reports when that compiles.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from ..jit import HAVE_NUMBA
from ..qp import QPStatus
from ..validation import FloatArray, as_float_array
from . import _kernel as kn
from . import step_spec as spec
from .laguerre_mpc import LaguerreMPC
from .online import OVERFLOW_MESSAGE, OnlineQP
from .step_spec import (
    FALLBACK_OF,
    STATUS_OF,
    Dim,
    FSlot,
    InfoSlot,
    ISlot,
    OutSlot,
    StateSlot,
    WorkISlot,
    WorkSlot,
)
from .types import ControllerState, DesignProperties, Fallback, Method, OnFailure, StepResult

__all__ = ["HAVE_NUMBA", "CompiledMPC", "KernelData", "kernel_data", "pack", "unpack"]


@dataclass(frozen=True, eq=False)
class KernelData:
    """The folded data of the compiled step.

    Attributes
    ----------
    dims : ndarray of int64, shape (Dim.COUNT,)
        Sizes and flags (:class:`~lagmpc.control.step_spec.Dim`).
    arrays : mapping of str to ndarray
        The arrays of :class:`~lagmpc.control.step_spec.FSlot` and
        :class:`~lagmpc.control.step_spec.ISlot` by their ``field`` name (``"Ms"``,
        ``"order"``, ...), also readable as attributes (``data.Ms``).
    """

    dims: np.ndarray
    arrays: Mapping[str, np.ndarray]

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"KernelData has no array {name!r}")

    @property
    def sizes(self) -> dict[str, int]:
        """The named sizes (:func:`lagmpc.control.step_spec.sizes`)."""
        return spec.sizes(self.dims)


_INT_FIELDS = frozenset(s.field for s in ISlot if s is not ISlot.COUNT)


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
    dims = np.zeros(int(Dim.COUNT), np.int64)
    for key, val in ((Dim.N, n), (Dim.M, m), (Dim.Q, q), (Dim.NETA, n_eta), (Dim.NS, n_s),
                     (Dim.NROWS, n_rows), (Dim.NRAW, n_raw), (Dim.NP, n_p),
                     (Dim.NR, Kr.shape[1]), (Dim.MAX_SWEEPS, s.max_sweeps),
                     (Dim.HILDRETH, int(s.method is Method.HILDRETH)),
                     (Dim.WARM, int(s.warm_start)), (Dim.PREVIEW, int(qp.preview)),
                     (Dim.ACTIVE_SET_FALLBACK, int(s.on_failure is OnFailure.ACTIVE_SET))):
        dims[key] = val
    b = qp.bounds
    arrays: dict[str, Any] = {
        "C": qp.C, "Kx": Kx, "Kr": Kr, "z0s": z0s, "L0": qp.L0,
        "bounds": np.concatenate([b.u_min, b.u_max, b.du_min, b.du_max]),
        "scalars": scalars, "slack_rows": cons.slack_rows, **rows}
    missing = {sl.field for sl in (*FSlot, *ISlot) if sl.name != "COUNT"} - set(arrays)
    if missing:  # a slot of the specification that kernel_data does not compute
        raise RuntimeError(f"kernel_data does not compute {sorted(missing)}")
    return KernelData(dims=dims, arrays={
        k: np.asarray(v, np.int64 if k in _INT_FIELDS else float) for k, v in arrays.items()})


def _segments(data: KernelData) -> list[int]:
    """Offsets of the state, output and workspace segments (absolute per buffer)."""
    named = data.sizes
    return [o for slots in (StateSlot, OutSlot, WorkSlot, WorkISlot)
            for o in spec.layout(slots, named)]


def pack(data: KernelData) -> tuple[FloatArray, np.ndarray]:
    """The flat buffers ``(fb, ib)`` of the kernel layout (:mod:`lagmpc.control.step_spec`):
    ``fb`` the :class:`~lagmpc.control.step_spec.FSlot` arrays; ``ib`` the sizes, the
    offsets of every array and segment, then the :class:`~lagmpc.control.step_spec.ISlot`
    arrays."""
    floats = [np.ascontiguousarray(data.arrays[s.field], float).ravel()
              for s in FSlot if s is not FSlot.COUNT]
    ints = [np.ascontiguousarray(data.arrays[s.field], np.int64).ravel()
            for s in ISlot if s is not ISlot.COUNT]
    f_off = np.cumsum([0] + [a.size for a in floats])
    i_off = spec.HEADER + np.cumsum([0] + [a.size for a in ints])
    ib = np.concatenate([data.dims, f_off, i_off, _segments(data), *ints]).astype(np.int64)
    return np.concatenate(floats), ib


def unpack(fb: FloatArray, ib: np.ndarray) -> KernelData:
    """Read :class:`KernelData` back from the buffers (shapes from the sizes in ``ib``)."""
    dims = ib[:int(Dim.COUNT)].copy()
    named = spec.sizes(dims)
    arrays: dict[str, np.ndarray] = {}
    for s in FSlot:
        if s is not FSlot.COUNT:
            a = fb[ib[spec.F_BASE + s]:ib[spec.F_BASE + s + 1]]
            arrays[s.field] = a.reshape(spec.evaluate(s.shape, named)).copy()
    for si in ISlot:
        if si is not ISlot.COUNT:
            arrays[si.field] = ib[ib[spec.I_BASE + si]:ib[spec.I_BASE + si + 1]].copy()
    return KernelData(dims=dims, arrays=arrays)


def workspace_sizes(dims: np.ndarray) -> tuple[int, int]:
    """Lengths of the float and integer workspaces of the step kernels
    (:func:`lagmpc.control._kernel.step_hildreth`, :func:`~lagmpc.control._kernel.step_active_set`)
    (:class:`~lagmpc.control.step_spec.WorkSlot`, :class:`~lagmpc.control.step_spec.WorkISlot`)."""
    named = spec.sizes(dims)
    return spec.layout(WorkSlot, named)[-1], spec.layout(WorkISlot, named)[-1]


class CompiledMPC(DesignProperties):
    """A compiled copy of a :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC`'s online step.

    Parameters
    ----------
    mpc : LaguerreMPC
        A built controller. Its online QP is shared (immutable); its memory is not used.

    Notes
    -----
    :meth:`step_u` is the lean call: state in, input out; it checks only the lengths and the
    finiteness of its arguments (in the kernel) and the returned array is overwritten by the
    next call. :meth:`step` validates its arguments and returns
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
        n = qp.n
        named = self.data.sizes
        s_off = spec.layout(StateSlot, named)
        o_off = spec.layout(OutSlot, named)
        self._st = np.zeros(s_off[-1])
        self._out = np.zeros(o_off[-1])
        self._info = np.zeros(int(InfoSlot.COUNT), dtype=np.int64)
        # named views of the state and the outputs (the kernel's segments)
        self._x_prev, self._u_prev, self._lam, self._has_prev = (
            self._st[s_off[k]:s_off[k + 1]] for k in range(int(StateSlot.COUNT)))
        self._u, self._du, z, self._clip = (
            self._out[o_off[k]:o_off[k + 1]] for k in range(int(OutSlot.COUNT)))
        self._eta, self._slack = z[:qp.n_eta], z[qp.n_eta:]
        # the same segments as slices, to cut one copy of the outputs per step()
        self._out_slices = (slice(o_off[0], o_off[1]), slice(o_off[1], o_off[2]),
                            slice(o_off[2], o_off[2] + qp.n_eta),
                            slice(o_off[2] + qp.n_eta, o_off[3]))
        self._row_scale = qp.data.d.copy() if qp.data is not None else np.ones(0)
        self._x_shape = (n,)
        self._r_shape = (qp.Np, qp.q) if qp.preview else (qp.q,)
        self._deferred: StepResult | None = None
        hildreth = qp.settings.method is Method.HILDRETH
        self._kernel = kn.step_hildreth if hildreth else kn.step_active_set
        self.reset()
        self._compile()

    # ------------------------------------------------------------------ state
    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, shape (n_u,)."""
        return self._u_prev.copy()

    def get_state(self) -> ControllerState:
        """A copy of the controller's memory."""
        x_prev = self._x_prev.copy() if self._has_prev[0] > 0.5 else None
        # the kernel keeps the multipliers of the scaled rows; the state holds them in the
        # units of the reference path (rows of M as built)
        return ControllerState(self._u_prev.copy(), x_prev, self._lam * self._row_scale)

    def set_state(self, state: ControllerState) -> None:
        """Restore a memory (validated with the reference controller's rules)."""
        new = self.qp.validated_state(state)
        self._write_state(new.u_prev, new.x_prev, new.multipliers)

    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past, as :meth:`LaguerreMPC.reset` (same validation)."""
        new = self.qp.check_state(u_prev, x_prev)
        self._write_state(new.u_prev, new.x_prev, new.multipliers)

    def _compile(self) -> None:
        """Compile the step kernel (or load it from numba's cache) now, not in the first
        step: a call on a zero state with copies of the buffers (nothing of ``self``
        changes)."""
        x = np.zeros(self._x_shape)
        r = np.zeros(int(np.prod(self._r_shape)))
        self._kernel(x, r, self._fb, self._ib, self._st.copy(), self._wf.copy(),
                     self._wi.copy(), self._out.copy(), self._info.copy())

    def _write_state(self, u_prev: FloatArray, x_prev: FloatArray | None,
                     lam: FloatArray) -> None:
        self._st[:] = 0.0
        self._wf[:] = 0.0  # an all-zero workspace: the warm-started solver starts cold
        self._wi[:] = 0
        self._u_prev[:] = u_prev
        self._lam[:] = lam / self._row_scale
        if x_prev is not None:
            self._x_prev[:] = x_prev
            self._has_prev[0] = 1.0
        self._deferred = None

    # ------------------------------------------------------------------ online
    def step_u(self, x: FloatArray, r: FloatArray) -> FloatArray:
        """One step: plant state ``x`` (n,) and references -> the input ``u`` (n_u,).

        ``r`` is ``r(k)`` (q,) in set-point mode or ``r(k+1..k+Np)`` (Np, q) in preview mode.
        Arrays must be C-contiguous float64; their lengths (``x`` and the flattened ``r``)
        and their finiteness are checked in the kernel, before any read (a ``ValueError``
        naming the parameter otherwise). Use :meth:`step` for a fully checked call. The
        returned array is overwritten by the next call.
        """
        if r.ndim != 1:
            r = r.reshape(-1)
        code = self._kernel(x, r, self._fb, self._ib, self._st, self._wf, self._wi, self._out,
                            self._info)
        if code == kn.STEP_DONE:
            self._deferred = None
        else:
            self._finish_step(code, x, r)
        return self._u

    def _finish_step(self, code: int, x: FloatArray, r: FloatArray) -> None:
        """A step the entry kernel did not complete: the fallback kernels, the reference step,
        or the error for the code."""
        args = (x, r, self._fb, self._ib, self._st, self._wf, self._wi, self._out, self._info)
        if code == kn.STEP_EXACT:
            code = kn.resume_exact(*args)
        if code == kn.STEP_RESCUE:
            code = kn.resume_rescue(*args)
        if code == kn.STEP_DONE:
            self._deferred = None
        elif code == kn.STEP_DEFER:
            self._defer(x, r)
        elif code == kn.STEP_OVERFLOW:
            raise ValueError(OVERFLOW_MESSAGE)
        elif code == kn.STEP_BAD_SHAPE:
            if np.shape(x) != self._x_shape:
                raise ValueError(f"Parameter x has shape {np.shape(x)} but should be "
                                 f"{self._x_shape}")
            raise ValueError(f"Parameter r has {np.size(r)} elements but should have shape "
                             f"{self._r_shape}")
        else:
            name = "x" if code == kn.STEP_BAD_X else "r"
            raise ValueError(f"Parameter {name} contains NaN or inf")

    def _defer(self, x: FloatArray, r: FloatArray) -> None:
        """Run the reference step from the kernel's (unchanged) state and copy it back."""
        qp = self.qp
        state = self.get_state()
        res = qp.step(x, r.reshape(qp.Np, qp.q) if qp.preview else r, state)
        self._write_state(state.u_prev, state.x_prev, state.multipliers)
        self._u[:] = res.u
        self._du[:] = res.du
        self._eta[:] = res.eta
        self._slack[:] = res.slack
        self._clip[0] = res.clip_correction
        self._deferred = res

    @property
    def last_status(self) -> QPStatus:
        """Status of the primary solver in the last step."""
        if self._deferred is not None:
            return self._deferred.status
        return STATUS_OF[int(self._info[InfoSlot.STATUS])]

    @property
    def last_fallback(self) -> Fallback:
        """Fallback used in the last step."""
        if self._deferred is not None:
            return self._deferred.fallback
        return FALLBACK_OF[int(self._info[InfoSlot.FALLBACK])]

    @property
    def last_iterations(self) -> int:
        """Primary solver's iterations in the last step."""
        if self._deferred is not None:
            return self._deferred.iterations
        return int(self._info[InfoSlot.ITERATIONS])

    @property
    def last_n_active(self) -> int:
        """Active rows (without the slacks' sign rows) in the last step."""
        if self._deferred is not None:
            return self._deferred.n_active
        return int(self._info[InfoSlot.N_ACTIVE])

    @property
    def last_eta(self) -> FloatArray:
        """Laguerre coefficients of the last step (a view, overwritten by the next call)."""
        return self._eta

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
        d = self._deferred
        if d is None:
            info = self._info
            status = STATUS_OF[int(info[InfoSlot.STATUS])]
            fallback = FALLBACK_OF[int(info[InfoSlot.FALLBACK])]
            iterations, n_active = int(info[InfoSlot.ITERATIONS]), int(info[InfoSlot.N_ACTIVE])
        else:
            status, fallback, iterations, n_active = d.status, d.fallback, d.iterations, d.n_active
        out = self._out.copy()  # one copy; the result's arrays are views of it
        su, sdu, seta, sslack = self._out_slices
        return StepResult(out[su], out[sdu], out[seta], out[sslack], status, fallback,
                          iterations, n_active, None, float(self._clip[0]),
                          time.perf_counter() - t0)


_F64 = np.dtype(np.float64)

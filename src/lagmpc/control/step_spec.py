"""The specification of the online step shared by the reference, numba and C implementations.

Everything the three implementations of :meth:`OnlineQP.step
<lagmpc.control.online.OnlineQP.step>` must agree on, written once:

* the codes: what a step returns (:class:`StepCode` for the numba kernel, :class:`CReturn`
  for the generated C), the primary solver's status (:class:`StatusCode`), the fallback used
  (:class:`FallbackCode`) and the configured failure policy (:class:`PolicyCode`), each with
  its mapping to the Python enums;
* the folded data of the compiled step: the sizes and flags at the head of the integer
  buffer (:class:`Dim`) and the named arrays of the float and integer buffers
  (:class:`FSlot`, :class:`ISlot`), each with its shape;
* the numba step's buffers: its state (:class:`StateSlot`), its outputs (:class:`OutSlot`,
  :class:`InfoSlot`) and its workspace (:class:`WorkSlot`, :class:`WorkISlot`);
* the generated C's workspace struct (:data:`C_WORKSPACE`) and constant arrays
  (:data:`C_ARRAYS`), kept in :mod:`lagmpc.control._step_spec_c` and re-exported here.

The solvers' own codes, tolerances and caps are in :mod:`lagmpc.qp.spec`. The compiled step
(:mod:`lagmpc.control.compiled`) packs and unpacks its buffers from these tables; the C
generator (:mod:`lagmpc.codegen`) renders the header's codes and workspace struct from them,
and the ctypes binding its offsets. A test compiles a probe that prints the C constants and
offsets and compares them with these.

Adding an array to the compiled step takes a member here (its name, shape and meaning) and
its computation in :func:`lagmpc.control.compiled.kernel_data`; a C data array also takes a
:class:`CArray` row (and its declaration where the C step reads it).

Shapes and extents are expressions in the design's sizes (see :func:`sizes`): ``N`` states,
``M`` inputs, ``Q`` outputs, ``NETA`` move parameters, ``NS`` slacks, ``NZ = NETA + NS``,
``NX = N + Q``, ``NROWS`` constraint rows, ``NRAW`` rows before merging, ``NP`` the length of
``p = [1; u(k-1); x; x - x(k-1)]``, ``NR`` the flattened preview window (0 in set-point
mode), and in C the extents ``DIM_*`` and ``DA_*`` of the header.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from typing import Any

from ..qp import QPStatus
from ..qp._daset import workspace_sizes as daset_workspace_sizes
from ..qp._gi import gi_workspace_sizes
from ._step_spec_c import C_ARRAYS, C_CONTROLLER, C_WORKSPACE, CArray, CMember
from .types import Fallback, OnFailure

__all__ = [
    "C_ARRAYS",
    "C_CONTROLLER",
    "C_WORKSPACE",
    "FALLBACK_OF",
    "F_BASE",
    "HEADER",
    "I_BASE",
    "O_BASE",
    "POLICY_OF",
    "STATUS_OF",
    "S_BASE",
    "WI_BASE",
    "W_BASE",
    "CArray",
    "CMember",
    "CReturn",
    "Dim",
    "FSlot",
    "FallbackCode",
    "ISlot",
    "InfoSlot",
    "OutSlot",
    "PolicyCode",
    "StateSlot",
    "StatusCode",
    "StepCode",
    "WorkISlot",
    "WorkSlot",
    "evaluate",
    "layout",
    "sizes",
]


class _Coded(enum.IntEnum):
    """An integer code with the sentence that documents it (``doc``)."""

    doc: str

    def __new__(cls, value: int, doc: str = "") -> _Coded:
        obj = int.__new__(cls, value)
        obj._value_ = value
        obj.doc = doc
        return obj


class StepCode(_Coded):
    """What the numba step kernel returns."""

    DONE = 0, "the kernel completed the step and updated the state"
    DEFER = 1, "the kernel did not complete the step; the state is unchanged"
    BAD_X = 2, "x holds NaN or inf; nothing was done"
    BAD_R = 3, "r holds NaN or inf; nothing was done"
    OVERFLOW = 4, ("finite x and r gave a non-finite unconstrained point or a NaN slack "
                   "(overflow); nothing was done")
    BAD_SHAPE = 5, "x or r has the wrong length; nothing was read or done"
    EXACT = 6, ("Hildreth stopped at its sweep cap: run the active-set fallback "
                "(resume_exact); the state is unchanged")
    RESCUE = 7, ("the dual active-set method did not certify an optimum: run the whitened "
                 "exact solve (resume_rescue); the state is unchanged")


class CReturn(_Coded):
    """What the generated ``<prefix>_step`` and ``<prefix>_reset`` return."""

    OK = 0, "step done, memory advanced"
    QP_FAILED = 1, "on_failure = raise and the QP failed: u = u(k-1), memory kept"
    BAD_INPUT = 2, ("a non-finite x or r, or an overflow of the QP they give\n"
                    "(or u0 outside the bounds in reset):\nu = u(k-1), memory kept")


class StatusCode(_Coded):
    """The primary solver's status (``info.status``; the numba step's ``info[0]``)."""

    OPTIMAL = 0, ""
    ITERATION_LIMIT = 1, ""
    INFEASIBLE = 2, ""
    NUMERICAL_ERROR = 3, ""


class FallbackCode(_Coded):
    """What produced the applied input (``info.fallback``; the numba step's ``info[3]``)."""

    NONE = 0, "the primary solver's optimum"
    ACTIVE_SET = 1, "the active-set method's optimum"
    HOLD = 2, "du = 0"
    CLIP = 3, "the primary solver's last iterate, projected"


class PolicyCode(_Coded):
    """The failure policy of a generated step (``<PREFIX>_ON_FAILURE``)."""

    ACTIVE_SET = 0, "run the active-set method; hold if it fails too"
    HOLD = 1, "du = 0"
    CLIP = 2, "the primary solver's last iterate, projected"
    RAISE = 3, "return ${PU}_QP_FAILED, input held, memory kept"


STATUS_OF: Mapping[int, QPStatus] = {
    StatusCode.OPTIMAL: QPStatus.OPTIMAL, StatusCode.ITERATION_LIMIT: QPStatus.ITERATION_LIMIT,
    StatusCode.INFEASIBLE: QPStatus.INFEASIBLE,
    StatusCode.NUMERICAL_ERROR: QPStatus.NUMERICAL_ERROR}
"""The :class:`~lagmpc.qp.QPStatus` of each :class:`StatusCode`."""
FALLBACK_OF: Mapping[int, Fallback] = {
    FallbackCode.NONE: Fallback.NONE, FallbackCode.ACTIVE_SET: Fallback.ACTIVE_SET,
    FallbackCode.HOLD: Fallback.HOLD, FallbackCode.CLIP: Fallback.CLIP}
"""The :class:`~lagmpc.control.types.Fallback` of each :class:`FallbackCode`."""
POLICY_OF: Mapping[OnFailure, PolicyCode] = {
    OnFailure.ACTIVE_SET: PolicyCode.ACTIVE_SET, OnFailure.HOLD: PolicyCode.HOLD,
    OnFailure.CLIP: PolicyCode.CLIP, OnFailure.RAISE: PolicyCode.RAISE}
"""The :class:`PolicyCode` of each :class:`~lagmpc.control.types.OnFailure`."""


class Dim(enum.IntEnum):
    """Sizes and flags at the head of the compiled step's integer buffer."""

    N = 0  # plant states
    M = 1  # inputs
    Q = 2  # outputs
    NETA = 3  # move parameters
    NS = 4  # slacks
    NROWS = 5  # unique constraint rows
    NRAW = 6  # raw rows before merging
    NP = 7  # length of p = [1; u_prev; x; dx]
    NR = 8  # length of the flattened preview window (0 in set-point mode)
    MAX_SWEEPS = 9
    HILDRETH = 10  # 1: Hildreth is the primary solver
    WARM = 11  # 1: warm start from the previous multipliers
    PREVIEW = 12
    ACTIVE_SET_FALLBACK = 13  # 1: on_failure = active-set (run in the kernel)
    COUNT = 14


class _Slot(enum.IntEnum):
    """A named array of a buffer: ``field`` (its name in Python), ``shape`` (an expression in
    the sizes, see :func:`evaluate`) and ``doc``."""

    field: str
    shape: str
    doc: str

    def __new__(cls, value: int, field: str = "", shape: str = "", doc: str = "") -> _Slot:
        obj = int.__new__(cls, value)
        obj._value_ = value
        obj.field = field
        obj.shape = shape
        obj.doc = doc
        return obj


class FSlot(_Slot):
    """Arrays of the compiled step's float buffer (offsets in the integer buffer)."""

    C = 0, "C", "(Q, N)", "output matrix"
    KX = 1, "Kx", "(NETA, NX)", "eta0 = -Kx xa + Kr r"
    KR = 2, "Kr", "(NETA, NR)", "preview gains"
    Z0S = 3, "z0s", "(NS,)", "unconstrained slacks"
    MS = 4, "Ms", "(NROWS, NZ)", "rows scaled to a unit diagonal of Hs"
    TD = 5, "Td", "(-1,)", "CSR values of the scaled right-hand-side map"
    HS = 6, "Hs", "(NROWS, NROWS)", "scaled Gram matrix, unit diagonal"
    PS = 7, "Ps", "(NZ, NROWS)", "z(lam) = z0 - Ps lam"
    G = 8, "G", "(NROWS, NZ)", "rows in the whitened variables (unit norm)"
    RF = 9, "Rf", "(NZ, NZ) if NROWS else (0,)", "upper-triangular factor of the Hessian E"
    MK = 10, "MK", "(NROWS, NX)", "Ms[:, :NETA] Kx (set-point fold)"
    CZ = 11, "CZ", "(NROWS,)", "Ms[:, NETA:] z0s"
    L0 = 12, "L0", "(M, NETA)", "first move du = L0 eta"
    BOUNDS = 13, "bounds", "(4 * M,)", "u_min, u_max, du_min, du_max"
    SCALARS = 14, "scalars", "(2,)", "tol_E, h_sum"
    COUNT = 15


class ISlot(_Slot):
    """Arrays of the compiled step's integer buffer, after the header and the offsets."""

    ORDER = 0, "order", "(NRAW,)", "raw rows grouped by unique row"
    STARTS = 1, "starts", "(NROWS,)", "group starts in ORDER"
    TDI = 2, "tdi", "(-1,)", "CSR column indices"
    TDP = 3, "tdp", "(NRAW + 1,)", "CSR row pointers"
    SLACK_ROWS = 4, "slack_rows", "(NROWS,)", "1 for the slacks' own s >= 0 rows"
    COUNT = 5


class StateSlot(_Slot):
    """The numba step's state vector (float)."""

    X_PREV = 0, "x_prev", "N", "x(k-1)"
    U_PREV = 1, "u_prev", "M", "u(k-1)"
    LAM = 2, "lam", "NROWS", "multipliers of the last accepted solution (scaled rows)"
    HAS_PREV = 3, "has_prev", "1", "1.0 once x(k-1) is known"
    COUNT = 4


class OutSlot(_Slot):
    """The numba step's float outputs."""

    U = 0, "u", "M", "input to apply"
    DU = 1, "du", "M", "applied du"
    Z = 2, "z", "NZ", "z = [eta; s] applied"
    CLIP = 3, "clip", "1", "largest change made by the projection onto the hard bounds"
    COUNT = 4


class InfoSlot(_Slot):
    """The numba step's integer outputs."""

    STATUS = 0, "status", "1", "StatusCode of the primary solver"
    ITERATIONS = 1, "iterations", "1", "Hildreth sweeps or active-set changes"
    N_ACTIVE = 2, "n_active", "1", "active rows without the slacks' sign rows"
    FALLBACK = 3, "fallback", "1", "FallbackCode"
    COUNT = 4


class WorkSlot(_Slot):
    """The numba step's float workspace (the dual active-set method's part persists between
    steps: its working set and factor are the warm start)."""

    XA = 0, "xa", "NX", "feedback state"
    Z = 1, "z", "NZ", "unconstrained point, then the solution"
    P = 2, "p", "NP", "right-hand-side parameter"
    GT = 3, "gt", "NROWS", "scaled right-hand sides"
    K = 4, "K", "NROWS", "scaled slacks of the unconstrained point"
    S = 5, "s", "NROWS", "slacks of Hildreth's iterate"
    LAM = 6, "lam", "NROWS", "multipliers of this step"
    WV = 7, "wv", "NZ", "whitened linear term"
    XI = 8, "xi", "NZ", "whitened iterate"
    GI = 9, "gi", "GI_F", "Goldfarb-Idnani's buffers"
    DASET = 10, "daset", "DA_F", "the dual active-set method's state"
    COUNT = 11


class WorkISlot(_Slot):
    """The numba step's integer workspace."""

    GI = 0, "gi", "GI_I", "Goldfarb-Idnani's buffers"
    DASET = 1, "daset", "DA_I", "the dual active-set method's state"
    COUNT = 2


F_BASE = int(Dim.COUNT)
"""Index in the integer buffer of the float arrays' offsets (``FSlot.COUNT + 1`` entries)."""
I_BASE = F_BASE + int(FSlot.COUNT) + 1
"""Index of the integer arrays' offsets (``ISlot.COUNT + 1`` entries, absolute in the
integer buffer)."""
S_BASE = I_BASE + int(ISlot.COUNT) + 1
"""Index of the state's segment offsets (:class:`StateSlot`), followed by those of the outputs
(:data:`O_BASE`), the float workspace (:data:`W_BASE`) and the integer workspace
(:data:`WI_BASE`)."""
O_BASE = S_BASE + int(StateSlot.COUNT) + 1
W_BASE = O_BASE + int(OutSlot.COUNT) + 1
WI_BASE = W_BASE + int(WorkSlot.COUNT) + 1
HEADER = WI_BASE + int(WorkISlot.COUNT) + 1
"""Length of the integer buffer's header (sizes and offsets) before its arrays."""


def sizes(dims: Any) -> dict[str, int]:
    """The named sizes of a design from its :class:`Dim` vector (``dims[Dim.N]``, ...),
    including ``NZ``, ``NX`` and the solver buffers ``GI_F``, ``GI_I``, ``DA_F``, ``DA_I``."""
    out = {d.name: int(dims[d]) for d in Dim if d is not Dim.COUNT}
    nz, rows = out["NETA"] + out["NS"], out["NROWS"]
    out.update(NZ=nz, NX=out["N"] + out["Q"])
    out["GI_F"], out["GI_I"] = gi_workspace_sizes(nz, rows)
    out["DA_F"], out["DA_I"] = daset_workspace_sizes(nz, rows)
    return out


def evaluate(expr: str, named: Mapping[str, int]) -> Any:
    """Value of a shape or extent expression (``"(NROWS, NZ)"``, ``"DIM_Z * DIM_Z"``) for
    the named sizes. The expressions are this module's own constants."""
    return eval(expr, {"__builtins__": {}}, dict(named))


def layout(slots: type[_Slot], named: Mapping[str, int]) -> list[int]:
    """Offsets of the segments of ``slots`` (in member order) and the total, from their
    lengths (``shape`` expressions)."""
    off = [0]
    for s in slots:
        if s.name != "COUNT":
            off.append(off[-1] + int(evaluate(s.shape, named)))
    return off

"""C99 code generation of the online step (see :func:`generate`)."""

from __future__ import annotations

import ctypes
import string
import textwrap
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..control.compiled import KernelData, kernel_data
from ..control.online import OnlineQP
from ..control.step_spec import C_ARRAYS, POLICY_OF, CArray, Dim
from ..control.types import Method, OnFailure
from ..qp import spec as qp_spec
from ._render import c_literal, header_blocks, workspace_ctypes, workspace_struct
from ._rhs_plan import rhs_plan
from ._signals import CLASSES, RowSignals, row_signals, signal_code

__all__ = ["GeneratedCode", "generate", "write_states"]

_PRECISION: dict[str, tuple[str, type, int]] = {
    # C type, numpy type, printf digits (tolerances: lagmpc.qp.spec.tolerances)
    "double": ("double", np.float64, 17),
    "single": ("float", np.float32, 9),
}
_REAL_ARRAYS = tuple(a.name for a in C_ARRAYS if a.kind == "real")
_PLAN_ARRAYS = ("Tc", "tmax", "rdest", "rgrp")  # the right-hand-side plan (see _rhs_plan)
_SIGNAL_ARRAYS = ("SW", "SZ", "ca", "cb", "gs", "cz", "sa", "sb", "js", "clamp", "order")
_DIM_NAMES = tuple(d.name for d in Dim if d is not Dim.COUNT)


@dataclass(frozen=True)
class GeneratedCode:
    """What :func:`generate` wrote.

    Attributes
    ----------
    out_dir : Path
        The directory holding the files.
    prefix : str
        C identifier prefix (``<prefix>.h``, ``<prefix>_step``, ...).
    precision : str
        ``"double"`` or ``"single"``.
    files : dict of str to Path
        ``header``, ``source``, ``data``, ``readme``, ``example``, ``bench``.
    data_bytes : int
        Bytes of constant data the step reads (the arrays of ``<prefix>_data.c``, without
        one-element placeholders of arrays this configuration does not use).
    workspace_bytes : int
        ``sizeof(<prefix>_workspace)`` computed from the member sizes (x86-64 / ILP32
        alignment of ``int`` and the float type; the compiled value is
        ``<prefix>_workspace_size()``).
    store_gram : bool
        Whether the Gram matrix and ``Ps`` are stored (faster solves, larger data).
    dims : dict of str to int
        Sizes and flags of the design; ``DASET`` is 1 when the exact solve is the
        warm-started dual active-set method (Gram stored) with Goldfarb-Idnani as its
        fallback, 0 when it is Goldfarb-Idnani alone; ``SIGNALS`` is 1 when that is the
        primary solver without the Gram matrix, on the rows' signals with its QR factor kept
        between steps (:mod:`lagmpc.codegen._signals`).
    extents : dict of str to int
        The header's sizes of the workspace struct's members (``c_extents``).
    substitutions : dict
        The template substitutions of the step (for files generated around it).
    flight : dict of str to int, optional
        With :func:`~lagmpc.codegen.generate_flight`: the sizes of ``<prefix>_control.h``.
    """

    out_dir: Path
    prefix: str
    precision: str
    files: dict[str, Path]
    data_bytes: int
    workspace_bytes: int
    store_gram: bool
    dims: dict[str, int]
    extents: dict[str, int]
    substitutions: dict[str, Any] = field(default_factory=dict)
    flight: dict[str, int] | None = None

    @property
    def sources(self) -> list[Path]:
        """The library's C sources (without the example and the harness)."""
        return [self.files[k] for k in ("source", "data", "control_source", "control_data")
                if k in self.files]

    @property
    def total_bytes(self) -> int:
        """Constant data plus workspace, bytes."""
        return self.data_bytes + self.workspace_bytes


def _rows_v(n_rows: int) -> int:
    """Rows rounded up to a multiple of 8: the padded length of the row loops that must
    vectorise at ``-O2`` for both precisions (GCC's cheap cost model wants trip counts that
    are multiples of the vector length)."""
    return -(-n_rows // 8) * 8


def _template(name: str) -> string.Template:
    """A template with the specification's blocks (``${policy_codes}``, ...,
    ``${workspace_struct}``) already rendered in."""
    text = resources.files("lagmpc.codegen").joinpath("templates", name).read_text("utf-8")
    return string.Template(string.Template(text).safe_substitute(_BLOCKS))


_BLOCKS = {**header_blocks(), "workspace_struct": workspace_struct()}


def _fmt(values: np.ndarray, digits: int, per_line: int = 4) -> str:
    flat = np.asarray(values).ravel()
    if flat.size == 0:
        return "    0"
    if np.issubdtype(flat.dtype, np.integer):
        items = [str(int(v)) for v in flat]
        per_line = 16
    else:
        items = []
        for v in flat:
            if np.isinf(v):
                items.append("INFINITY" if v > 0 else "-INFINITY")
            else:
                items.append(f"{float(v):.{digits}e}")
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return "    " + ",\n    ".join(lines)


def _check_prefix(prefix: Any) -> str:
    if not isinstance(prefix, str) or not prefix.isidentifier() or not prefix.isascii():
        raise ValueError(f"Parameter prefix must be a C identifier, got {prefix!r}")
    return prefix


def _online_qp(controller: Any) -> OnlineQP:
    qp = getattr(controller, "qp", None)
    if not isinstance(qp, OnlineQP):
        raise TypeError("Parameter controller must be a LaguerreMPC (or CompiledMPC) with an "
                        f"online QP, got {type(controller).__name__}")
    return qp


def _substitutions(qp: Any, precision: str, prefix: str, store_gram: bool
                   ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The template substitutions of a design, and the derived sizes the writer needs."""
    ctype, ntype, digits = _PRECISION[precision]
    tols = qp_spec.tolerances(precision)
    data = kernel_data(qp)
    dims = {name: v for name, v in data.sizes.items() if name in _DIM_NAMES}
    n, m, q = dims["N"], dims["M"], dims["Q"]
    n_eta, n_s, n_rows = dims["NETA"], dims["NS"], dims["NROWS"]
    n_z, n_x = n_eta + n_s, n + q
    n_p = 1 + m + 2 * n
    if dims["NROWS"] and dims["NP"] != n_p:
        raise ValueError(f"unexpected right-hand-side parameter length {dims['NP']} != {n_p}")
    preview = bool(dims["PREVIEW"])
    n_r = qp.Np * q if preview else q
    hildreth = qp.settings.method is Method.HILDRETH
    daset = uses_daset(qp, store_gram)
    used = _used_arrays(n_rows, preview, hildreth, store_gram, qp.settings.on_failure)
    if daset and precision == "single":  # DA_VERIFY: every slack rechecked, by columns
        used.add("MsT")
    da_dim, da_rows = (n_z + 1, n_rows) if daset else (1, 1)
    plan = rhs_plan(data, n_rows)
    signals = uses_signals(qp, store_gram)
    sig = _signals(data, signals)
    szc, sig_rows = signal_code(sig.SZ)
    sources = {**{k: getattr(plan, k) for k in _PLAN_ARRAYS},
               **{k: getattr(sig, k) for k in _SIGNAL_ARRAYS}, "SZc": szc}
    int_max = max([1] + [int(np.abs(sources[k]).max(initial=0))
                         for k in ("rdest", "rgrp", "sa", "sb", "js", "clamp", "order")])
    idx = "unsigned short" if int_max < 65535 else "int"
    idx_bytes = 2 if idx == "unsigned short" else 4
    real_bytes = np.dtype(ntype).itemsize
    subs = {
        "P": prefix, "PU": prefix.upper(), "version": __version__, "real": ctype,
        "single": int(precision == "single"), "n": n, "m": m, "q": q, "n_eta": n_eta,
        "n_s": n_s, "n_z": n_z, "n_x": n_x, "n_rows": n_rows, "n_raw": dims["NRAW"],
        "n_p": n_p, "n_r": n_r, "Np": qp.Np, "preview": int(preview),
        "hildreth": int(hildreth), "warm": dims["WARM"], "max_sweeps": dims["MAX_SWEEPS"],
        "gi_max_iter": qp_spec.exact_iteration_cap(n_z, n_rows), "store_gram": int(store_gram),
        "on_failure": int(POLICY_OF[qp.settings.on_failure]),
        "on_failure_name": qp.settings.on_failure.value,
        "dim_rows": max(1, n_rows), "dim_z": max(1, n_z), "idx": idx,
        "dim_raw": max(1, dims["NRAW"]), "rhs_rows": plan.code,
        "n_sig": sig.n_signals, "dim_sig": sig.n_signals, "n_clamp": int(sig.clamp.size),
        "sig_rows": sig_rows,
        **{f"rc{k}": e for k, e in enumerate(sig.class_ends)},  # (pairs, class) per class
        "gi_screen": c_literal(qp_spec.GI_SCREEN),
        "gi_recentres": qp_spec.exact_iteration_cap(n_z, n_rows),  # (exact: unbounded)
        "n_rows_v": _rows_v(n_rows), "dim_rows_v": max(1, _rows_v(n_rows)),
        "tol_E": repr(float(data.scalars[0])), "h_sum": repr(float(data.scalars[1])),
        "daset": int(daset), "da_dim": da_dim, "da_rows": da_rows, "signals": int(signals),
        "primal_hildreth": int(workspace_conditions(qp, store_gram)["PRIMAL_HILDRETH"]),
        "da_sing_tol": c_literal(tols.da_sing), "da_p_tol": c_literal(tols.da_p),
        "da_cycle_rel": c_literal(tols.da_cycle_rel), "da_verify": int(precision == "single"),
        "da_pivot_tol": c_literal(qp_spec.PIVOT_TOL),
        "da_refactor_every": c_literal(qp_spec.REFACTOR_EVERY),
        "da_cycle_tol": c_literal(qp_spec.CYCLE_TOL),
        "da_numerical": c_literal(qp_spec.DASET_NUMERICAL),
        "gi_optimal": c_literal(qp_spec.GI_OPTIMAL),
        "gi_infeasible": c_literal(qp_spec.GI_INFEASIBLE),
        "gi_max_iter_code": c_literal(qp_spec.GI_MAX_ITER),
        "gi_numerical": c_literal(qp_spec.GI_NUMERICAL),
        "eps64": c_literal(tols.eps64), "gi_tol_rel": c_literal(tols.gi_rel),
        "gi_dep_tol": c_literal(tols.gi_dep), "gi_ratio_tol": c_literal(tols.gi_ratio),
        "design": (f"n={n} states, {m} inputs, {q} outputs, {n_eta} Laguerre coefficients, "
                   f"{n_s} slacks, {n_rows} constraint rows, Np={qp.Np}, "
                   f"{'preview' if preview else 'set-point'} mode, primary solver "
                   f"{qp.settings.method.value}, on_failure={qp.settings.on_failure.value}, "
                   f"{precision} precision"),
    }
    subs["design_comment"] = "\n".join(
        " *   " + line for line in textwrap.wrap(str(subs["design"]), 88))
    subs["store_gram_word"] = "yes" if store_gram else "no (products recomputed from the rows)"
    derived = {"data": data, "dims": dims, "n": n, "m": m, "n_x": n_x, "n_p": n_p,
               "n_rows": n_rows, "n_z": n_z, "n_r": n_r, "daset": daset, "da_dim": da_dim,
               "signals": signals,
               "da_rows": da_rows, "used": used, "ctype": ctype, "ntype": ntype,
               "sources": sources, "n_raw": max(1, dims["NRAW"]),
               "digits": digits, "idx": idx, "idx_bytes": idx_bytes,
               "real_bytes": real_bytes,
               "extents": c_extents(n=n, m=m, n_x=n_x, n_p=n_p, n_rows=n_rows, n_z=n_z,
                                    n_raw=dims["NRAW"], daset=daset, n_sig=sig.n_signals)}
    return subs, derived


def _signals(data: KernelData, signals: bool) -> RowSignals:
    """The rows' signal form when the step's primary solver is Goldfarb-Idnani on the signals
    (a one-signal placeholder otherwise)."""
    if signals:
        return row_signals(data)
    n_rows = data.sizes["NROWS"]
    z, zi = np.zeros(max(1, n_rows)), np.zeros(max(1, n_rows), np.int64)
    return RowSignals(SW=np.zeros((1, 1)), SZ=np.zeros((1, 1)), sa=zi, sb=zi, ca=z, cb=z,
                      js=zi, gs=z, cz=z, clamp=np.zeros(0, np.int64), order=zi,
                      class_ends=(0,) * (2 * len(CLASSES)))


def uses_signals(qp: OnlineQP, store_gram: bool) -> bool:
    """Whether the generated primary solver is Goldfarb-Idnani on the rows' signals (without
    the Gram matrix, its QR factor kept between steps)."""
    return qp.n_rows > 0 and not store_gram and qp.settings.method is not Method.HILDRETH


def workspace_conditions(qp: OnlineQP, store_gram: bool) -> dict[str, bool]:
    """The values of the workspace members' conditions (:class:`~lagmpc.control.step_spec.
    CMember`) for a design."""
    return {"DASET": uses_daset(qp, store_gram), "SIGNALS": uses_signals(qp, store_gram),
            "PRIMAL_HILDRETH": not store_gram and qp.settings.method is Method.HILDRETH}


def uses_daset(qp: OnlineQP, store_gram: bool) -> bool:
    """Whether the generated exact solve is the warm-started dual active-set method (it needs
    the Gram matrix) rather than Goldfarb-Idnani alone."""
    use_gi = qp.n_rows > 0 and (qp.settings.method is not Method.HILDRETH
                                or qp.settings.on_failure is OnFailure.ACTIVE_SET)
    return use_gi and store_gram


def design_extents(qp: OnlineQP, store_gram: bool) -> dict[str, int]:
    """:func:`c_extents` of a design (what its generated header defines)."""
    n, m = qp.n, qp.n_u
    n_sig = _signals(kernel_data(qp), uses_signals(qp, store_gram)).n_signals
    return c_extents(n=n, m=m, n_x=n + qp.q, n_p=1 + m + 2 * n, n_rows=qp.n_rows,
                     n_z=qp.n_z, n_raw=qp.constraints.T.shape[0] if qp.n_rows else 0,
                     daset=uses_daset(qp, store_gram), n_sig=n_sig)


def c_extents(*, n: int, m: int, n_x: int, n_p: int, n_rows: int, n_z: int, n_raw: int,
              daset: bool, n_sig: int = 1) -> dict[str, int]:
    """The sizes the generated header defines for the workspace struct's extents
    (:data:`lagmpc.control.step_spec.C_WORKSPACE`); ``n_sig`` signals of the rows."""
    da_dim, da_rows = (n_z + 1, n_rows) if daset else (1, 1)
    return {"N": n, "M": m, "NX": n_x, "NP": n_p, "DIM_ROWS": max(1, n_rows),
            "DIM_Z": max(1, n_z), "DIM_RAW": max(1, n_raw),
            "DIM_ROWS_V": max(1, _rows_v(n_rows)), "DA_DIM": da_dim, "DA_ROWS": da_rows,
            "DIM_SIG": max(1, n_sig)}


def generate(controller: Any, out_dir: str | Path, *, precision: str = "double",
             prefix: str = "lagmpc", store_gram: bool | None = None,
             max_changes: int | None = None) -> GeneratedCode:
    """Write a self-contained C99 library of ``controller``'s online step.

    The generator reads :func:`lagmpc.control.compiled.kernel_data` of the controller's
    :class:`~lagmpc.control.online.OnlineQP` -- the folded data the numba step uses -- and
    writes ``<prefix>.h`` (API, workspace struct, codes), ``<prefix>.c`` (the step),
    ``<prefix>_data.c`` (static const arrays), ``README.md``, an example ``main.c`` and a
    replay/timing harness ``bench_main.c``. The library allocates nothing, includes only
    ``<math.h>`` and ``<stddef.h>``, and all its loops are bounded at generation time.

    Parameters
    ----------
    controller : LaguerreMPC or CompiledMPC
        A built controller (its design and solver settings; its memory is not read).
    out_dir : str or Path
        Directory to write (created if missing; files are overwritten).
    precision : {"double", "single"}
        Floating-point type of the generated step.
    prefix : str
        C identifier prefix of every file and symbol (default ``"lagmpc"``).
    store_gram : bool, optional
        Store the Gram matrix ``Hs`` (and ``Ps``; for the preview mode ``Ms``) as constant data
        (faster Hildreth sweeps and active-set updates) or recompute its products from the
        unit rows ``G`` (``O(n_z)`` per row; the data shrink by about ``n_rows^2``
        numbers). Default: stored in double precision, not stored in single precision (the
        small-memory target). With the Gram stored the exact solve is the warm-started dual
        active-set method of the numba step (:func:`lagmpc.qp._daset.daset_solve_z`, its
        working set and LDL' factor kept in the workspace between steps) with
        Goldfarb-Idnani as its fallback; without it, Goldfarb-Idnani alone.
    max_changes : int, optional
        Cap on the active-set changes of one solve (``<PREFIX>_GI_MAX_ITER``; default
        :func:`lagmpc.qp.spec.exact_iteration_cap`, ``10 (n_z + n_rows)``, which an exact
        solve never meets). A small cap bounds the work of every step: when Goldfarb-Idnani
        on the rows' signals (the primary solver without the Gram matrix) reaches it, the
        step applies its last iterate (dual feasible, every row of its active set met),
        projected onto the hard bounds, and reports ``ITERATION_LIMIT`` with fallback
        ``CLIP`` (``HOLD`` with ``on_failure="hold"``); the kept factor carries the solve
        on at the next step. The cap also limits the passes over every row after the first
        to :data:`lagmpc.qp.spec.GI_RECENTRES` (past them the solve stops likewise).

    Returns
    -------
    GeneratedCode
    """
    qp = _online_qp(controller)
    if precision not in _PRECISION:
        raise ValueError(f"Parameter precision must be 'double' or 'single', got {precision!r}")
    prefix = _check_prefix(prefix)
    if store_gram is None:
        store_gram = precision == "double"
    if not isinstance(store_gram, bool):
        raise TypeError(f"Parameter store_gram must be a bool, got {type(store_gram).__name__}")
    if max_changes is not None and (isinstance(max_changes, bool)
                                    or not isinstance(max_changes, int) or max_changes < 1):
        raise ValueError(f"Parameter max_changes must be a positive int, got {max_changes!r}")
    subs, d = _substitutions(qp, precision, prefix, store_gram)
    if max_changes is not None:  # bounded work: the changes and the passes over the rows
        subs["gi_max_iter"] = max_changes
        subs["gi_recentres"] = qp_spec.GI_RECENTRES
    data, dims, used = d["data"], d["dims"], d["used"]
    n_x, n_p, n_rows, n_z = d["n_x"], d["n_p"], d["n_rows"], d["n_z"]
    n_r = d["n_r"]
    ctype, ntype, digits = d["ctype"], d["ntype"], d["digits"]
    idx, idx_bytes = d["idx"], d["idx_bytes"]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"header": out / f"{prefix}.h", "source": out / f"{prefix}.c",
             "data": out / f"{prefix}_data.c", "readme": out / "README.md",
             "example": out / "main.c", "bench": out / "bench_main.c"}
    files["header"].write_text(_template("header.h.in").substitute(subs), "utf-8")
    files["source"].write_text(_template("step.c.in").substitute(subs), "utf-8")
    data_text, data_bytes = _data_file(data, d["sources"], prefix, ctype, ntype, digits, idx,
                                       idx_bytes, used, n_rows)
    files["data"].write_text(data_text, "utf-8")
    ws_bytes = ctypes.sizeof(workspace_ctypes(
        d["extents"], ctypes.c_float if precision == "single" else ctypes.c_double,
        conditions=workspace_conditions(qp, store_gram)))
    plant = controller.plant
    steps = 50
    files["example"].write_text(_template("main.c.in").substitute(
        subs, A=_fmt(plant.A, 17), B=_fmt(plant.B, 17), steps=steps, every=10,
        dt=f"{plant.dt:g}", y0_index=int(np.argmax(np.abs(plant.C[0])))), "utf-8")
    files["bench"].write_text(_template("bench_main.c.in").substitute(subs), "utf-8")
    files["readme"].write_text(_template("README.md.in").substitute(
        subs, data_bytes=data_bytes, ws_bytes=ws_bytes, total_bytes=data_bytes + ws_bytes,
        total_kib=f"{(data_bytes + ws_bytes) / 1024:.1f}",
        arrays=", ".join(a for a in _REAL_ARRAYS if a in used)), "utf-8")
    return GeneratedCode(out, prefix, precision, files, data_bytes, ws_bytes, store_gram,
                         {**dims, "NZ": n_z, "NX": n_x, "NR": n_r, "NP": n_p,
                          **{k: int(v) for k, v in workspace_conditions(qp, store_gram).items()}},
                         d["extents"], subs)


def _used_arrays(n_rows: int, preview: bool, hildreth: bool, store_gram: bool,
                 on_failure: OnFailure) -> set[str]:
    """The constant arrays the generated step reads in this configuration."""
    used = {"C", "KxT", "z0s", "L0", "bounds"}
    if preview:
        used.add("KrT")
    if n_rows == 0:
        return used
    use_gi = not hildreth or on_failure is OnFailure.ACTIVE_SET
    used |= {"Tc", "rdest", "rgrp", "slack_rows"}
    if not store_gram and not hildreth and n_rows:  # (single precision: the bound of |gt|)
        used.add("tmax")
    if not store_gram and not hildreth:  # Goldfarb-Idnani on the rows' signals
        return used | {"SW", "SZ", "SZc", "ca", "cb", "gs", "cz", "sa", "sb", "js", "clamp",
                       "order", "Rf"}
    if not store_gram:  # primal Hildreth (and GI, its fallback) on the whitened rows
        return used | {"G", "Rf"} | ({"G"} if preview else {"MKT", "CZ"})
    used |= {"Ms"} if preview else {"MKT", "CZ"}
    if use_gi:  # the warm-started dual active-set method (Hs, Ps, Ms), GI its fallback
        used |= {"G", "Rf", "Hs", "GT", "PsT", "Ms"}
    if hildreth:
        used |= {"Hs", "PsT"}
    return used


def _c_array(arr: CArray, data: KernelData, sources: dict[str, np.ndarray], n_rows: int
             ) -> np.ndarray:
    """The values of one constant array, flat, in the stored form of :class:`CArray`
    (``sources``: the right-hand-side plan's and the signals' arrays by name)."""
    a: np.ndarray = np.asarray(sources[arr.source] if arr.source in sources
                               else getattr(data, arr.source))
    if a.ndim == 2 and arr.form == "padded":  # (NZ, NROWS_V): the transpose, rows padded
        a = np.pad(a.T, ((0, 0), (0, _rows_v(n_rows) - n_rows)))
    elif a.ndim == 2 and arr.form == "transposed":
        a = a.T
    return a.ravel()


_C_TYPE = {"real": "{prefix}_real", "idx": "{idx}", "uchar": "unsigned char"}


def _data_file(data: KernelData, sources: dict[str, np.ndarray], prefix: str, ctype: str,
               ntype: type, digits: int, idx: str, idx_bytes: int, used: set[str],
               n_rows: int) -> tuple[str, int]:
    lines = [f"/* {prefix}_data.c -- generated by lagmpc {__version__}: the constant data of "
             f"the step",
             " * (lagmpc.control.compiled.kernel_data of the design; row-major, names ending in",
             " * T hold the transpose). Arrays this configuration does not read are",
             " * one-element placeholders. */",
             f'#include "{prefix}.h"', "", "#include <math.h>", ""]
    total = 0
    nbytes = {"real": np.dtype(ntype).itemsize, "idx": idx_bytes, "uchar": 1}
    for arr in C_ARRAYS:  # lagmpc.control.step_spec: names, sources and stored forms
        dtype = ntype if arr.kind == "real" else np.int64
        a: np.ndarray = np.asarray(_c_array(arr, data, sources, n_rows), dtype=dtype)
        if arr.name not in used or a.size == 0:
            a = np.zeros(1, dtype)
        else:
            total += a.size * nbytes[arr.kind]
        decl = _C_TYPE[arr.kind].format(prefix=prefix, idx=idx)
        lines.append(f"const {decl} {prefix}_{arr.name}[{a.size}] = {{\n{_fmt(a, digits)}\n}};")
    lines += ["", f"size_t {prefix}_data_size(void) {{ return {total}u; }}", ""]
    return "\n".join(lines), total


def write_states(path: str | Path, X: np.ndarray, R: np.ndarray) -> None:
    """Write recorded states for ``bench_main``: int64 count, then per step ``x`` and ``r``.

    Parameters
    ----------
    X : ndarray, shape (n_steps, n)
    R : ndarray, shape (n_steps, NR)
        The references as the step takes them (flattened windows in preview mode).
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    R = np.ascontiguousarray(np.asarray(R, dtype=np.float64).reshape(X.shape[0], -1))
    with open(path, "wb") as f:
        f.write(np.array([X.shape[0]], "<i8").tobytes())
        f.write(np.hstack([X, R]).astype("<f8").tobytes())

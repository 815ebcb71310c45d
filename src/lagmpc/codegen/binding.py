"""A ctypes binding of the generated C step that behaves as a controller."""

from __future__ import annotations

import ctypes
import hashlib
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..control.online import OVERFLOW_MESSAGE, OnlineQP
from ..control.step_spec import FALLBACK_OF, STATUS_OF, CReturn
from ..control.types import ControllerState, DesignProperties, QPFailureError, StepResult
from ..validation import FloatArray
from ._render import workspace_ctypes

__all__ = ["CController", "default_cache_dir"]

OK, QP_FAILED, BAD_INPUT = int(CReturn.OK), int(CReturn.QP_FAILED), int(CReturn.BAD_INPUT)


def default_cache_dir() -> Path:
    """``$LAGMPC_CACHE``, else ``~/.cache/lagmpc`` (``$XDG_CACHE_HOME/lagmpc``) if writable,
    else ``<tempdir>/lagmpc-cache``."""
    env = os.environ.get("LAGMPC_CACHE")
    if env:
        return Path(env)
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "lagmpc"
    try:
        base.mkdir(parents=True, exist_ok=True)
        if os.access(base, os.W_OK):
            return base
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / "lagmpc-cache"


class CController(DesignProperties):
    """The generated C step of a controller, loaded with ctypes, as a controller.

    Parameters
    ----------
    mpc : LaguerreMPC or CompiledMPC
        A built controller (a CompiledMPC: its LaguerreMPC); the C library is generated
        from its online QP, built with the system C compiler (``-std=c99 -O2 -shared
        -fPIC``) and cached by the hash of the generated sources.
    precision : {"double", "single"}
    cache_dir : path, optional
        Where the library is generated and built (default
        :func:`~lagmpc.codegen.binding.default_cache_dir`).
    store_gram, max_changes : optional
        See :func:`lagmpc.codegen.generate`.
    library : path, optional
        Load this already built shared library (generated from the same design) instead.

    Attributes
    ----------
    warm_dual_active_set : bool or None
        Whether the generated exact solve is the warm-started dual active-set method
        (``GeneratedCode.dims["DASET"]``; ``None`` for a given ``library``).

    Notes
    -----
    :meth:`step` validates its arguments as the reference controller does and returns a
    :class:`~lagmpc.control.types.StepResult` (``max_violation`` is ``None``; the status of a
    capped Hildreth solve is ``ITERATION_LIMIT``, where the reference may prove
    ``INFEASIBLE``). :meth:`step_u` checks only the lengths of ``x`` and ``r``. With
    ``on_failure="raise"`` a failed QP raises :class:`~lagmpc.control.types.QPFailureError`
    and leaves the memory unchanged.

    Raises
    ------
    lagmpc.codegen.BuildError
        When no C compiler is found or it fails.
    """

    def __init__(self, mpc: Any, *, precision: str = "double",
                 cache_dir: str | Path | None = None, store_gram: bool | None = None,
                 library: str | Path | None = None, prefix: str = "lagmpc",
                 max_changes: int | None = None) -> None:
        from .generator import design_extents, generate, workspace_conditions

        if not hasattr(mpc, "check_step_args"):
            mpc = getattr(mpc, "mpc", mpc)  # a CompiledMPC: the LaguerreMPC it compiled
        qp = getattr(mpc, "qp", None)
        if not isinstance(qp, OnlineQP) or not hasattr(mpc, "check_step_args"):
            raise TypeError(f"Parameter mpc must be a LaguerreMPC, got {type(mpc).__name__}")
        self.mpc = mpc
        self.qp = qp
        self.precision = precision
        if library is None:
            code, self.code_dir, library = build_cached(
                lambda out: generate(mpc, out, precision=precision, prefix=prefix,
                                     store_gram=store_gram, max_changes=max_changes),
                cache_dir, prefix)
            self.warm_dual_active_set: bool | None = bool(code.dims["DASET"])
        else:
            self.warm_dual_active_set = None
        self.library = Path(library)
        self._lib = ctypes.CDLL(str(self.library))
        self._dtype = np.float32 if precision == "single" else np.float64
        real = ctypes.c_float if precision == "single" else ctypes.c_double
        gram = precision == "double" if store_gram is None else bool(store_gram)
        # the workspace struct, laid out from lagmpc.control.step_spec.C_WORKSPACE
        Workspace = workspace_ctypes(design_extents(qp, gram), real,
                                     conditions=workspace_conditions(qp, gram))

        class Info(ctypes.Structure):
            _fields_ = [("status", ctypes.c_int), ("fallback", ctypes.c_int),
                        ("iterations", ctypes.c_int), ("n_active", ctypes.c_int),
                        ("clip", real)]

        cdll = self._lib
        p = prefix
        lib_ws_size = getattr(cdll, f"{p}_workspace_size")
        lib_ws_size.restype = ctypes.c_size_t
        if int(lib_ws_size()) != ctypes.sizeof(Workspace):
            raise ValueError(f"Parameter library: {self.library} has a workspace of "
                             f"{int(lib_ws_size())} bytes where this design's has "
                             f"{ctypes.sizeof(Workspace)} (built from another design, "
                             "precision or store_gram)")
        self._ws = Workspace()
        self._wsp = ctypes.cast(ctypes.pointer(self._ws), ctypes.c_void_p)
        self._step = getattr(cdll, f"{p}_step")
        self._step.restype = ctypes.c_int
        self._step.argtypes = [ctypes.c_void_p] * 4 + [ctypes.POINTER(Info)]
        self._reset = getattr(cdll, f"{p}_reset")
        self._reset.restype = ctypes.c_int
        self._reset.argtypes = [ctypes.c_void_p] * 3
        self._info = Info()
        self._infop = ctypes.pointer(self._info)
        n, m = qp.n, qp.n_u
        self._x = np.zeros(n, self._dtype)
        self._r = np.zeros(qp.Np * qp.q if qp.preview else qp.q, self._dtype)
        self._u = np.zeros(m, self._dtype)
        self._xv, self._rv = self._x.data, self._r.data  # memoryviews of the buffers
        self._xp = self._x.ctypes.data
        self._rp = self._r.ctypes.data
        self._up = self._u.ctypes.data
        # views of the state and the last solution in the workspace struct
        ws: Any = self._ws
        self._x_prev = np.ctypeslib.as_array(ws.x_prev)
        self._u_prev = np.ctypeslib.as_array(ws.u_prev)
        self._lam = np.ctypeslib.as_array(ws.lam)[:qp.n_rows]
        self._z = np.ctypeslib.as_array(ws.z)
        self._du = np.ctypeslib.as_array(ws.du)
        self.reset()

    # ------------------------------------------------------------------ controller protocol
    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, shape (n_u,)."""
        return np.array(self._u_prev, dtype=np.float64)

    def get_state(self) -> ControllerState:
        """A copy of the controller's memory (multipliers in the reference's units)."""
        qp = self.qp
        has_prev = bool(self._ws.has_prev)
        lam = self._lam.astype(float)
        if qp.data is not None:
            lam = lam * qp.data.d  # the C step keeps them in scaled-row units
        return ControllerState(self._u_prev.astype(float),
                               self._x_prev.astype(float) if has_prev else None, lam)

    def set_state(self, state: ControllerState) -> None:
        """Restore a memory (validated with the reference controller's rules). Without the
        Gram matrix, Goldfarb-Idnani's factor kept between steps is not part of it: the next
        step starts cold from the multipliers (the same QP, solved to rounding)."""
        qp = self.qp
        new = qp.validated_state(state)
        lam = new.multipliers
        self.reset(u_prev=new.u_prev, x_prev=new.x_prev)
        if qp.data is not None:
            self._lam[:] = lam / qp.data.d

    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past, as :meth:`~lagmpc.control.laguerre_mpc.LaguerreMPC.reset` (same
        validation)."""
        new = self.qp.check_state(u_prev, x_prev)
        u0 = np.ascontiguousarray(new.u_prev, self._dtype)
        x0 = None if new.x_prev is None else np.ascontiguousarray(new.x_prev, self._dtype)
        code = self._reset(self._wsp, u0.ctypes.data,
                           None if x0 is None else x0.ctypes.data)
        if code != OK:  # the bounds rounded to single precision
            raise ValueError("Parameter u_prev is outside the input bounds")

    def step_u(self, x: FloatArray, r: FloatArray) -> np.ndarray:
        """One lean step: ``x`` (n,), ``r`` ((q,) or (Np, q)) -> ``u`` (n_u,), a view
        overwritten by the next call.

        Only the lengths of ``x`` and of the flattened ``r`` are checked here (a
        ``ValueError`` naming the parameter), their finiteness in C. They are copied into
        the step's own buffers through memoryviews, which never broadcast (a length-1 array
        filled the buffer) and cost less than numpy's assignment; another type, precision or
        layout takes the checked numpy copy.
        """
        try:
            self._xv[:] = x.data
            self._rv[:] = (r if r.ndim == 1 else r.reshape(-1)).data
        except (AttributeError, TypeError, ValueError, NotImplementedError):
            self._copy_checked(x, r)
        code = self._step(self._wsp, self._xp, self._rp, self._up, self._infop)
        if code == QP_FAILED:
            info = self._info
            raise QPFailureError(f"QP solver returned {STATUS_OF[info.status].value} after "
                                 f"{info.iterations} iterations (generated C step)")
        if code == BAD_INPUT:
            if np.isfinite(self._x).all() and np.isfinite(self._r).all():
                raise ValueError(OVERFLOW_MESSAGE)
            raise ValueError("Parameter x or r contains NaN or inf")
        return self._u

    def _copy_checked(self, x: Any, r: Any) -> None:
        """Copy ``x`` and ``r`` with numpy after checking their lengths (the path of another
        precision, type or layout than the buffers')."""
        qp = self.qp
        if np.ndim(x) != 1 or np.size(x) != self._x.size:
            raise ValueError(f"Parameter x has shape {np.shape(x)} but should be "
                             f"{self._x.shape}")
        if np.size(r) != self._r.size:
            want = (qp.Np, qp.q) if qp.preview else (qp.q,)
            raise ValueError(f"Parameter r has {np.size(r)} elements but should have shape "
                             f"{want}")
        self._x[:] = x
        self._r[:] = np.reshape(r, -1)

    def step(self, x: Any, r: Any) -> StepResult:
        """A validated step returning a :class:`~lagmpc.control.types.StepResult`."""
        t0 = time.perf_counter()
        x, r_arr = self.mpc.check_step_args(x, r)
        u = self.step_u(x, r_arr).astype(float)
        info, qp = self._info, self.qp
        z = self._z.astype(float)
        return StepResult(u=u, du=self._du.astype(float), eta=z[:qp.n_eta],
                          slack=z[qp.n_eta:qp.n_z], status=STATUS_OF[info.status],
                          fallback=FALLBACK_OF[info.fallback], iterations=int(info.iterations),
                          n_active=int(info.n_active), max_violation=None,
                          clip_correction=float(info.clip),
                          solve_time=time.perf_counter() - t0)


def build_cached(make: Any, cache_dir: str | Path | None, prefix: str
                 ) -> tuple[Any, Path, Path]:
    """Generate with ``make(out_dir) -> GeneratedCode`` into the cache, build the shared
    library once per distinct source (the folder is named by the hash of the generated
    files), and return ``(code, folder, library)``."""
    from .build import build_shared

    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    tmp = Path(tempfile.mkdtemp(prefix="gen-", dir=_mkdir(root)))
    code = make(tmp)
    h = hashlib.sha256()
    headers = [p for k, p in code.files.items() if k.endswith("header")]
    for f in (*headers, *code.sources):
        h.update(f.read_bytes())
    final = root / f"{prefix}-{h.hexdigest()[:16]}"
    lib = final / f"lib{prefix}.so"
    if not lib.is_file():
        build_shared(code)
        try:
            tmp.rename(final)
        except OSError:  # built concurrently by another process: use ours
            final = tmp
        lib = final / f"lib{prefix}.so"
    else:
        _rmtree(tmp)
    return code, final, lib


def _mkdir(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def _rmtree(p: Path) -> None:
    import shutil

    shutil.rmtree(p, ignore_errors=True)

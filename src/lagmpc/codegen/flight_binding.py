"""A ctypes binding of the generated whole flight controller (``<prefix>_control``)."""

from __future__ import annotations

import ctypes
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..control.flight import FlightController
from ..control.online import OVERFLOW_MESSAGE
from ..control.step_spec import C_CONTROLLER, FALLBACK_OF, STATUS_OF, CReturn
from ..control.types import QPFailureError, StepResult
from ..validation import FloatArray, as_float_array
from ._render import workspace_ctypes
from .binding import build_cached

__all__ = ["CFlightController"]


class CFlightController:
    """The generated C of a :class:`~lagmpc.control.flight.FlightController`, loaded with
    ctypes: ``control`` runs ``<prefix>_control`` (filter, state assembly, step, output
    map) on a measurement.

    Parameters
    ----------
    flight : FlightController
        The design (its controller's online QP, filter, layout and output map); its own
        memory is not used.
    precision : {"double", "single"}
    cache_dir : path, optional
        Where the library is generated and built (default
        :func:`~lagmpc.codegen.binding.default_cache_dir`).
    store_gram : bool, optional
        See :func:`lagmpc.codegen.generate`.
    prefix : str

    Raises
    ------
    lagmpc.codegen.BuildError
        When no C compiler is found or it fails.
    """

    def __init__(self, flight: FlightController, *, precision: str = "double",
                 cache_dir: str | Path | None = None, store_gram: bool | None = None,
                 prefix: str = "lagmpc") -> None:
        from .flight import flight_extents, generate_flight
        from .generator import design_extents, workspace_conditions

        if not isinstance(flight, FlightController):
            raise TypeError(f"Parameter flight must be a FlightController, got "
                            f"{type(flight).__name__}")
        self.flight = flight
        self.code, self.code_dir, self.library = build_cached(
            lambda out: generate_flight(flight, out, precision=precision, prefix=prefix,
                                        store_gram=store_gram), cache_dir, prefix)
        self.precision = precision
        self._lib = ctypes.CDLL(str(self.library))
        real = ctypes.c_float if precision == "single" else ctypes.c_double
        self._dtype = np.float32 if precision == "single" else np.float64
        mpc = getattr(flight.controller, "mpc", flight.controller)
        qp = mpc.qp
        self.qp = qp
        gram = precision == "double" if store_gram is None else bool(store_gram)
        Workspace = workspace_ctypes(design_extents(qp, gram), real,
                                     conditions=workspace_conditions(qp, gram))
        Tail = workspace_ctypes(flight_extents(flight), real, conditions={},
                                members=C_CONTROLLER)
        Controller = type("Controller", (ctypes.Structure,),
                          {"_fields_": [("step", Workspace), *Tail._fields_]})
        size = getattr(self._lib, f"{prefix}_controller_size")
        size.restype = ctypes.c_size_t
        if int(size()) != ctypes.sizeof(Controller):
            raise ValueError(f"the generated controller struct has {int(size())} bytes where "
                             f"lagmpc.control.step_spec lays out {ctypes.sizeof(Controller)}")

        class Info(ctypes.Structure):
            _fields_ = [("status", ctypes.c_int), ("fallback", ctypes.c_int),
                        ("iterations", ctypes.c_int), ("n_active", ctypes.c_int),
                        ("clip", real)]

        self._c = Controller()
        self._cp = ctypes.cast(ctypes.pointer(self._c), ctypes.c_void_p)
        self._init = getattr(self._lib, f"{prefix}_control_init")
        self._init.argtypes = [ctypes.c_void_p]
        self._control = getattr(self._lib, f"{prefix}_control")
        self._control.restype = ctypes.c_int
        self._control.argtypes = [ctypes.c_void_p] * 6 + [ctypes.POINTER(Info)]
        self._info = Info()
        ex = self.code.flight or {}
        self._y = np.zeros(max(1, ex.get("NY", 0)), self._dtype)
        self._tel = np.zeros(max(1, ex.get("NT", 0)), self._dtype)
        self._r = np.zeros(qp.Np * qp.q if qp.preview else qp.q, self._dtype)
        self._u = np.zeros(qp.n_u, self._dtype)
        self._v = np.zeros(max(1, ex.get("NV", 0)), self._dtype)
        self._ny, self._nt, self._nv = ex.get("NY", 0), ex.get("NT", 0), ex.get("NV", 0)
        ws: Any = self._c
        self._xc = np.ctypeslib.as_array(ws.xc)
        self._u_prev = np.ctypeslib.as_array(ws.step.u_prev)
        self.reset()

    @property
    def plant(self) -> Any:
        """The design model."""
        return self.flight.plant

    @property
    def preview(self) -> bool:
        """The controller's reference mode."""
        return self.flight.preview

    @property
    def Np(self) -> int:
        """The controller's horizon."""
        return self.flight.Np

    @property
    def u_prev(self) -> FloatArray:
        """The last input, shape (n_u,)."""
        return np.array(self._u_prev, dtype=np.float64)

    @property
    def state(self) -> FloatArray:
        """The design state the last step was given, shape (n,)."""
        return np.array(self._xc, dtype=np.float64)

    def reset(self) -> None:
        """``<prefix>_control_init``: the estimate from x0, no past commands, ``u(k-1) = 0``."""
        self._init(self._cp)

    def control(self, y: Any, telemetry: Any, r: Any) -> tuple[StepResult, FloatArray | None]:
        """One sample (as :meth:`FlightController.control
        <lagmpc.control.flight.FlightController.control>`): the step's result and the actuator
        commands (``None`` without an output map).

        Raises
        ------
        ValueError
            For non-finite inputs (nothing is changed).
        QPFailureError
            With ``on_failure="raise"`` when the QP failed (the memory is kept).
        """
        self._y[:self._ny] = as_float_array("y", y, shape=(self._ny,), allow_inf=True)
        if self._nt:
            self._tel[:] = as_float_array("telemetry", telemetry, shape=(self._nt,),
                                          allow_inf=True)
        self._r[:] = np.asarray(r, dtype=float).reshape(-1)
        t0 = time.perf_counter()
        code = self._control(self._cp, self._y.ctypes.data, self._tel.ctypes.data,
                             self._r.ctypes.data, self._u.ctypes.data, self._v.ctypes.data,
                             ctypes.byref(self._info))
        elapsed = time.perf_counter() - t0
        if code == int(CReturn.QP_FAILED):
            raise QPFailureError("QP solver failed (generated C controller)")
        if code == int(CReturn.BAD_INPUT):
            finite = (np.isfinite(self._y).all() and np.isfinite(self._tel).all()
                      and np.isfinite(self._r).all())
            raise ValueError(OVERFLOW_MESSAGE if finite
                             else "Parameter y, telemetry or r contains NaN or inf")
        info = self._info
        res = StepResult(u=self._u.astype(float), du=np.asarray(self._c.step.du,
                                                                dtype=float).copy(),
                         eta=np.asarray(self._c.step.z, dtype=float)[:self.qp.n_eta].copy(),
                         slack=np.asarray(self._c.step.z, dtype=float)[
                             self.qp.n_eta:self.qp.n_z].copy(),
                         status=STATUS_OF[info.status], fallback=FALLBACK_OF[info.fallback],
                         iterations=int(info.iterations), n_active=int(info.n_active),
                         max_violation=None, clip_correction=float(info.clip),
                         solve_time=elapsed)
        return res, (self._v[:self._nv].astype(float) if self._nv else None)

"""Processor-in-the-loop of the whole flight controller (``<prefix>_control``)."""

from __future__ import annotations

import ctypes
import time
from pathlib import Path
from typing import Any

import numpy as np

from ...control.flight import FlightController
from ...control.online import OVERFLOW_MESSAGE
from ...control.step_spec import FALLBACK_OF, STATUS_OF, CReturn
from ...control.types import QPFailureError, StepResult
from ...validation import FloatArray, as_float_array
from ..binding import default_cache_dir
from .cycles import CycleEstimate, CycleModel
from .emulator import FLASH, CortexM
from .pil import _cached_build
from .toolchain import TARGETS, TargetBuild

__all__ = ["PILFlightController"]


class PILFlightController:
    """The generated whole flight controller running on an emulated Cortex-M4F.

    As :class:`~lagmpc.codegen.PILController` for the step, but every sample runs
    ``<prefix>_control`` (:func:`lagmpc.codegen.generate_flight`: the steady-state Kalman
    filter, the state assembly, the step and the output map) on the target: the host writes
    the measurement, the telemetry and the reference into the firmware's globals, calls its
    ``pil_control()`` and reads the input, the actuator commands and the step's info back.
    :meth:`control` has the signature of
    :meth:`FlightController.control <lagmpc.control.flight.FlightController.control>`.

    Parameters
    ----------
    flight : FlightController
        The design; its own memory is not used.
    precision, store_gram, target, cache_dir, prefix, counter, flash_reads, extra_flags
        As :class:`~lagmpc.codegen.PILController`.

    Attributes
    ----------
    firmware : TargetBuild
    warm_dual_active_set : bool
        Whether the generated step is the warm dual active-set step (Gram stored).
    instruction_counts : ndarray of int
        Exact instructions of every sample (the whole ``pil_control()`` call).
    cycle_estimates : list of CycleEstimate
    """

    def __init__(self, flight: FlightController, *, precision: str = "single",
                 store_gram: bool | None = None, target: str = "cortex-m4f",
                 cache_dir: str | Path | None = None, prefix: str = "lagmpc",
                 counter: str = "auto", flash_reads: bool = False,
                 extra_flags: tuple[str, ...] = ()) -> None:
        from ..flight import flight_extents, generate_flight

        if not isinstance(flight, FlightController):
            raise TypeError(f"Parameter flight must be a FlightController, got "
                            f"{type(flight).__name__}")
        if target not in TARGETS or not TARGETS[target].emulated:
            raise ValueError("Parameter target must be 'cortex-m4f' or 'cortex-m7', got "
                             f"{target!r}")
        self.flight = flight
        mpc = getattr(flight.controller, "mpc", flight.controller)
        self.qp = mpc.qp
        self.precision = precision
        gram = precision == "double" if store_gram is None else bool(store_gram)
        root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.firmware: TargetBuild = _cached_build(
            lambda out: generate_flight(flight, out, precision=precision, prefix=prefix,
                                        store_gram=gram), root, precision, prefix, target,
            tuple(extra_flags))
        self.emulator = CortexM(self.firmware.elf,
                                cpu="cortex-m4" if target == "cortex-m4f" else "cortex-m7",
                                counter=counter,
                                watch_reads=(FLASH[0], FLASH[0] + FLASH[1] - 1)
                                if flash_reads else None)
        self._model = (CycleModel(self.emulator.read, flash_reads=flash_reads)
                       if target == "cortex-m4f" else None)
        self._dtype: np.dtype[Any] = np.dtype("<f4" if precision == "single" else "<f8")
        ext = flight_extents(flight)
        em = self.emulator
        self._ny = flight.assembly.n_measurements
        self._nt = len(flight.assembly.layout.lagged) if flight.assembly.telemetry_used else 0
        self._nv = 0 if flight.output_map is None else flight.output_map.n_outputs
        self._a = {name: em.address(name) for name in
                   ("pil_c", "pil_y", "pil_tel", "pil_cr", "pil_cu", "pil_v", "pil_cinfo")}
        self._info = np.dtype([("status", "<i4"), ("fallback", "<i4"), ("iterations", "<i4"),
                               ("n_active", "<i4"), ("clip", self._dtype)], align=True)
        self._m = ext["M"]
        self.instruction_counts_list: list[int] = []
        self.cycle_estimates: list[CycleEstimate] = []
        self._wall = 0.0
        real = ctypes.c_float if precision == "single" else ctypes.c_double
        from ..generator import uses_daset

        self.warm_dual_active_set = uses_daset(self.qp, gram)
        self._step_fields = self._step_offsets(real, gram)
        self.reset()

    def _step_offsets(self, real: Any, gram: bool) -> dict[str, int]:
        """Offsets of ``u_prev``, ``du`` and ``z`` in the controller struct (the step's
        workspace is its first member)."""
        from .._render import workspace_ctypes
        from ..generator import design_extents, workspace_conditions

        layout = workspace_ctypes(design_extents(self.qp, gram), real,
                                  conditions=workspace_conditions(self.qp, gram))
        return {name: int(getattr(layout, name).offset) for name in ("u_prev", "du", "z")}

    # ------------------------------------------------------------------ helpers
    def _put(self, name: str, values: Any) -> None:
        self.emulator.write(self._a[name],
                            np.ascontiguousarray(values, self._dtype).tobytes())

    def _get(self, address: int, n: int) -> np.ndarray:
        return np.frombuffer(self.emulator.read(address, n * self._dtype.itemsize),
                             self._dtype).astype(float)

    # ------------------------------------------------------------------ controller protocol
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
        """``u(k-1)`` as the target holds it, shape (n_u,)."""
        return self._get(self._a["pil_c"] + self._step_fields["u_prev"], self._m)

    @property
    def instruction_counts(self) -> np.ndarray:
        """Exact instructions of every sample since construction or :meth:`clear_counts`."""
        return np.array(self.instruction_counts_list, dtype=np.int64)

    @property
    def stack_bytes(self) -> int:
        """The stack's measured high-water mark over every call so far, bytes."""
        return self.emulator.stack_used()

    def clear_counts(self) -> None:
        """Forget the recorded counts and estimates."""
        self.instruction_counts_list.clear()
        self.cycle_estimates.clear()

    def reset(self) -> None:
        """``<prefix>_control_init`` on the target."""
        self.emulator.call("pil_control_init")

    def control(self, y: Any, telemetry: Any, r: Any) -> tuple[StepResult, FloatArray | None]:
        """One sample on the target (see :meth:`FlightController.control
        <lagmpc.control.flight.FlightController.control>`); records its instruction count.

        Raises
        ------
        ValueError
            Non-finite inputs (nothing is changed on the target).
        QPFailureError
            With ``on_failure="raise"`` when the QP failed.
        """
        y = as_float_array("y", y, shape=(self._ny,), allow_inf=True)
        self._put("pil_y", y)
        if self._nt:
            self._put("pil_tel", as_float_array("telemetry", telemetry, shape=(self._nt,),
                                                allow_inf=True))
        r = np.asarray(r, dtype=float).reshape(-1)
        self._put("pil_cr", r)
        t0 = time.perf_counter()
        run = self.emulator.call("pil_control")
        self._wall = time.perf_counter() - t0
        self.instruction_counts_list.append(run.instructions)
        est = self._model.estimate(run) if self._model is not None else None
        if est is not None:
            self.cycle_estimates.append(est)
        code = run.value if run.value < 2**31 else run.value - 2**32
        info = np.frombuffer(self.emulator.read(self._a["pil_cinfo"], self._info.itemsize),
                             self._info)[0]
        if code == int(CReturn.QP_FAILED):
            raise QPFailureError("QP solver failed (generated flight controller on the "
                                 "emulated target)")
        if code == int(CReturn.BAD_INPUT):
            finite = np.isfinite(y).all() and np.isfinite(r).all() and (
                not self._nt or np.isfinite(np.asarray(telemetry, dtype=float)).all())
            raise ValueError(OVERFLOW_MESSAGE if finite
                             else "Parameter y, telemetry or r contains NaN or inf")
        base = self._a["pil_c"]
        z = self._get(base + self._step_fields["z"], self.qp.n_z)
        res = StepResult(u=self._get(self._a["pil_cu"], self._m),
                         du=self._get(base + self._step_fields["du"], self._m),
                         eta=z[:self.qp.n_eta], slack=z[self.qp.n_eta:],
                         status=STATUS_OF[int(info["status"])],
                         fallback=FALLBACK_OF[int(info["fallback"])],
                         iterations=int(info["iterations"]), n_active=int(info["n_active"]),
                         max_violation=None, clip_correction=float(info["clip"]),
                         solve_time=est.seconds if est is not None else self._wall)
        v = self._get(self._a["pil_v"], self._nv) if self._nv else None
        return res, v

"""Processor-in-the-loop: the generated step on an emulated Cortex-M4F, as a controller."""

from __future__ import annotations

import ctypes
import hashlib
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ...control.online import OVERFLOW_MESSAGE, OnlineQP
from ...control.step_spec import C_WORKSPACE, FALLBACK_OF, STATUS_OF, CReturn
from ...control.types import ControllerState, DesignProperties, QPFailureError, StepResult
from ...validation import FloatArray
from .._render import workspace_ctypes
from ..binding import default_cache_dir
from ..build import BuildError
from .cycles import CycleEstimate, CycleModel
from .emulator import FLASH, CortexM
from .toolchain import TARGETS, TargetBuild, build_target, find_cross_compiler, firmware_flags

__all__ = ["PILController", "example_loop"]

_OK, _QP_FAILED, _BAD_INPUT = int(CReturn.OK), int(CReturn.QP_FAILED), int(CReturn.BAD_INPUT)
_KINDS = {m.name: m.kind for m in C_WORKSPACE}
_INT_KINDS: dict[str, np.dtype[Any]] = {"int": np.dtype("<i4"), "uchar": np.dtype("u1")}


class PILController(DesignProperties):
    """The generated C step running on an emulated Cortex-M4F, as a controller.

    Processor-in-the-loop: the design's step is generated (:func:`lagmpc.codegen.generate`),
    cross-compiled with the bare-metal firmware (:func:`~lagmpc.codegen.embedded.build_target`,
    ``arm-none-eabi-gcc -O2 -std=c99``, warnings as errors) and executed instruction by
    instruction by unicorn's Cortex-M4 model in this process. Every :meth:`step` writes ``x``
    and ``r`` into the firmware's globals, calls its ``pil_step()`` and reads ``u``, the
    step's info and its memory back; the plant (ours or RotorPy) stays on the host. It has the
    interface of :class:`~lagmpc.codegen.CController` and also records the exact number of
    instructions of every step and a cycle estimate (:mod:`~lagmpc.codegen.embedded.cycles`).

    Parameters
    ----------
    mpc : LaguerreMPC or CompiledMPC
        A built controller (a CompiledMPC: its LaguerreMPC).
    precision : {"single", "double"}
        The step's floating-point type (the Cortex-M4F's FPU is single precision; double runs
        in software floating point).
    store_gram : bool, optional
        See :func:`lagmpc.codegen.generate` (default: not stored in single precision).
    target : {"cortex-m4f", "cortex-m7"}
        The processor (the cycle model covers only the Cortex-M4F).
    cache_dir : path, optional
        Where the code is generated and the firmware built, by hash of the sources and
        flags (default :func:`~lagmpc.codegen.binding.default_cache_dir`).
    prefix : str
        C identifier prefix of the generated code.
    counter : {"auto", "native", "python"}
        The emulator's instruction counter (:class:`~lagmpc.codegen.embedded.emulator.CortexM`).
    flash_reads : bool
        Also count the data words read from flash, for the cycle model's pessimistic
        ``cycles_flash`` (about 4x slower emulation).
    extra_flags : tuple of str
        Appended to the target's compiler flags (:func:`~.toolchain.firmware_flags`).
    firmware : TargetBuild, optional
        Run this already built firmware of the same design instead of building one.

    Attributes
    ----------
    firmware : TargetBuild
        The ELF, its flags and its sizes.
    instruction_counts : ndarray of int
        Instructions of every step since construction or :meth:`clear_counts` (exact).
    cycle_estimates : list of CycleEstimate
        The estimate of every step (empty without a cycle model).

    Notes
    -----
    Counting: unicorn's block hook adds the decoded Thumb-2 length of every executed block;
    this is exact and equals QEMU's TCG-plugin count on the same firmware (see
    :mod:`~lagmpc.codegen.embedded.emulator`). A step's count covers ``pil_step()``, i.e.
    ``<prefix>_step`` and the few instructions of its wrapper. :meth:`step` reports as
    ``solve_time`` the estimated time on the chip (cycles at 168 MHz) when there is a cycle
    model, else the host's wall time of the emulated call.

    Raises
    ------
    lagmpc.codegen.BuildError
        The cross compiler is missing (the message says how to install it) or failed.
    ImportError
        unicorn or capstone is missing (``pip install 'lagmpc[embedded]'``).
    """

    def __init__(self, mpc: Any, *, precision: str = "single", store_gram: bool | None = None,
                 target: str = "cortex-m4f", cache_dir: str | Path | None = None,
                 prefix: str = "lagmpc", counter: str = "auto", flash_reads: bool = False,
                 extra_flags: tuple[str, ...] = (), firmware: TargetBuild | None = None) -> None:
        from ..generator import design_extents, generate, uses_daset, workspace_conditions

        if not hasattr(mpc, "check_step_args"):
            mpc = getattr(mpc, "mpc", mpc)  # a CompiledMPC: the LaguerreMPC it compiled
        qp = getattr(mpc, "qp", None)
        if not isinstance(qp, OnlineQP) or not hasattr(mpc, "check_step_args"):
            raise TypeError(f"Parameter mpc must be a LaguerreMPC, got {type(mpc).__name__}")
        if target not in TARGETS or not TARGETS[target].emulated:
            raise ValueError("Parameter target must be 'cortex-m4f' or 'cortex-m7', got "
                             f"{target!r}")
        if precision not in ("single", "double"):
            raise ValueError(f"Parameter precision must be 'double' or 'single', got "
                             f"{precision!r}")
        self.mpc, self.qp, self.precision = mpc, qp, precision
        gram = precision == "double" if store_gram is None else bool(store_gram)
        if firmware is None:
            root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
            firmware = _cached_build(
                lambda out: generate(mpc, out, precision=precision, prefix=prefix,
                                     store_gram=gram), root, precision, prefix, target,
                tuple(extra_flags))
        self.firmware = firmware
        self.warm_dual_active_set = uses_daset(qp, gram)
        self.emulator = CortexM(firmware.elf, cpu="cortex-m4" if target == "cortex-m4f"
                                else "cortex-m7", counter=counter,
                                watch_reads=(FLASH[0], FLASH[0] + FLASH[1] - 1)
                                if flash_reads else None)
        self._model = (CycleModel(self.emulator.read, flash_reads=flash_reads)
                       if target == "cortex-m4f" else None)
        self._dtype: np.dtype[Any] = np.dtype("<f4" if precision == "single" else "<f8")
        real = ctypes.c_float if precision == "single" else ctypes.c_double
        self._layout = workspace_ctypes(design_extents(qp, gram), real,
                                        conditions=workspace_conditions(qp, gram))
        em = self.emulator
        size = em.call(f"{prefix}_workspace_size").value
        if size != ctypes.sizeof(self._layout):
            raise ValueError(f"Parameter firmware: {firmware.elf} has a workspace of {size} "
                             f"bytes where this design's has {ctypes.sizeof(self._layout)} "
                             "(built from another design, precision or store_gram)")
        self._prefix = prefix
        self._ws = em.address("pil_ws")
        self._px, self._pr = em.address("pil_x"), em.address("pil_r")
        self._pu, self._pinfo = em.address("pil_u"), em.address("pil_info")
        self._info = np.dtype([("status", "<i4"), ("fallback", "<i4"), ("iterations", "<i4"),
                               ("n_active", "<i4"), ("clip", self._dtype)], align=True)
        self._nr = qp.Np * qp.q if qp.preview else qp.q
        self.instruction_counts_list: list[int] = []
        self.cycle_estimates: list[CycleEstimate] = []
        self._wall = 0.0
        em.call(f"{prefix}_init", self._ws)
        self.reset()

    # ------------------------------------------------------------------ target memory
    def _field(self, name: str, count: int | None = None) -> np.ndarray:
        f = getattr(self._layout, name)
        kind = _INT_KINDS.get(_KINDS[name], self._dtype)
        n = f.size // kind.itemsize if count is None else count
        return np.frombuffer(self.emulator.read(self._ws + f.offset, n * kind.itemsize), kind)

    def _put(self, address: int, values: Any) -> None:
        self.emulator.write(address, np.ascontiguousarray(values, self._dtype).tobytes())

    # ------------------------------------------------------------------ controller protocol
    @property
    def u_prev(self) -> FloatArray:
        """``u(k-1)``, shape (n_u,)."""
        return self._field("u_prev").astype(np.float64)

    @property
    def instruction_counts(self) -> np.ndarray:
        """Exact instructions of every step since construction or :meth:`clear_counts`."""
        return np.array(self.instruction_counts_list, dtype=np.int64)

    @property
    def last_estimate(self) -> CycleEstimate | None:
        """The cycle estimate of the last step (``None`` before one, or without a model)."""
        return self.cycle_estimates[-1] if self.cycle_estimates else None

    @property
    def stack_bytes(self) -> int:
        """The stack's high-water mark of every call so far, bytes (measured: the start-up
        painted the stack, and the intact words are counted)."""
        return self.emulator.stack_used()

    def clear_counts(self) -> None:
        """Forget the recorded counts and estimates."""
        self.instruction_counts_list.clear()
        self.cycle_estimates.clear()

    def get_state(self) -> ControllerState:
        """A copy of the controller's memory (multipliers in the reference's units)."""
        qp = self.qp
        has_prev = bool(self._field("has_prev", 1)[0])
        lam = self._field("lam")[:qp.n_rows].astype(float)
        if qp.data is not None:
            lam = lam * qp.data.d  # the C step keeps them in scaled-row units
        return ControllerState(self._field("u_prev").astype(float),
                               self._field("x_prev").astype(float) if has_prev else None, lam)

    def set_state(self, state: ControllerState) -> None:
        """Restore a memory (validated with the reference controller's rules). Without the
        Gram matrix, Goldfarb-Idnani's factor kept between steps is not part of it: the next
        step starts cold from the multipliers (the same QP, solved to rounding)."""
        new = self.qp.validated_state(state)
        self.reset(u_prev=new.u_prev, x_prev=new.x_prev)
        if self.qp.data is not None:
            self._put(self._ws + self._layout.lam.offset, new.multipliers / self.qp.data.d)

    def reset(self, *, u_prev: Any = None, x_prev: Any = None) -> None:
        """Forget the past, as :meth:`~lagmpc.control.laguerre_mpc.LaguerreMPC.reset` (same
        validation)."""
        new = self.qp.check_state(u_prev, x_prev)
        self._put(self._pu, new.u_prev)
        if new.x_prev is not None:
            self._put(self._px, new.x_prev)
        code = self.emulator.call(f"{self._prefix}_reset", self._ws, self._pu,
                                  0 if new.x_prev is None else self._px).value
        if code != _OK:  # the bounds rounded to single precision
            raise ValueError("Parameter u_prev is outside the input bounds")

    def step_u(self, x: FloatArray, r: FloatArray) -> np.ndarray:
        """One unchecked step on the target: ``x`` (n,), ``r`` ((q,) or (Np, q)) -> ``u``
        (n_u,); its instruction count and estimate are recorded."""
        self._put(self._px, x)
        self._put(self._pr, np.asarray(r).reshape(-1))
        t0 = time.perf_counter()
        run = self.emulator.call("pil_step")
        self._wall = time.perf_counter() - t0
        self.instruction_counts_list.append(run.instructions)
        if self._model is not None:
            est = self._model.estimate(run)
            if est is not None:
                self.cycle_estimates.append(est)
        code = run.value if run.value < 2**31 else run.value - 2**32
        if code == _QP_FAILED:
            info = self._read_info()
            raise QPFailureError(f"QP solver returned {STATUS_OF[int(info['status'])].value} "
                                 f"after {int(info['iterations'])} iterations (generated C "
                                 "step on the emulated target)")
        if code == _BAD_INPUT:
            if np.isfinite(x).all() and np.isfinite(r).all():
                raise ValueError(OVERFLOW_MESSAGE)
            raise ValueError("Parameter x or r contains NaN or inf")
        return np.frombuffer(self.emulator.read(self._pu, self.qp.n_u * self._dtype.itemsize),
                             self._dtype).copy()

    def _read_info(self) -> np.ndarray:
        return np.frombuffer(self.emulator.read(self._pinfo, self._info.itemsize),
                             self._info)[0]

    def step(self, x: Any, r: Any) -> StepResult:
        """A validated step returning a :class:`~lagmpc.control.types.StepResult`
        (``solve_time``: see the class notes)."""
        x, r_arr = self.mpc.check_step_args(x, r)
        u = self.step_u(x, r_arr).astype(float)
        info, qp = self._read_info(), self.qp
        z = self._field("z").astype(float)
        est = self.last_estimate
        seconds = est.seconds if est is not None and self._model is not None else self._wall
        return StepResult(u=u, du=self._field("du").astype(float), eta=z[:qp.n_eta],
                          slack=z[qp.n_eta:qp.n_z], status=STATUS_OF[int(info["status"])],
                          fallback=FALLBACK_OF[int(info["fallback"])],
                          iterations=int(info["iterations"]), n_active=int(info["n_active"]),
                          max_violation=None, clip_correction=float(info["clip"]),
                          solve_time=seconds)


def _cached_build(make: Any, root: Path, precision: str, prefix: str, target: str,
                  extra_flags: tuple[str, ...]) -> TargetBuild:
    """Generate with ``make(out_dir) -> GeneratedCode`` and build into ``root``, by hash of the
    sources, the firmware files, the flags and the compiler; a build of the same hash is
    reused."""
    from .elf import read_elf
    from .toolchain import compiler_version, firmware_dir

    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="pil-", dir=root))
    code = make(tmp)
    h = hashlib.sha256()
    for f in (*(p for k, p in code.files.items() if k.endswith("header")), *code.sources):
        h.update(f.read_bytes())
    fwd = firmware_dir(tmp / "hash.fw", prefix, control="control_header" in code.files)
    h.update(b"rendered firmware")  # (builds keyed on the templates alone are not reused)
    for f in sorted(fwd.iterdir()):  # the firmware as rendered (not only its templates)
        h.update(f.name.encode() + f.read_bytes())
    shutil.rmtree(fwd)
    cc = find_cross_compiler()
    flags = (*firmware_flags(target, precision), *extra_flags)
    h.update(repr((target, flags, cc)).encode())
    final = root / f"pil-{target}-{h.hexdigest()[:16]}"
    name = f"{prefix}_{target}.elf"
    if (final / name).is_file():
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        try:
            build_target(code, target, extra_flags=extra_flags)
        except BuildError:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        try:
            tmp.rename(final)
        except OSError:  # built concurrently by another process: use ours
            final = tmp
    elf = final / name
    return TargetBuild(TARGETS[target], elf, read_elf(elf).sizes, flags,
                       compiler_version(cc or ""), prefix)


def example_loop(controller: Any, steps: int = 50) -> np.ndarray:
    """Close the generated example's loop (``main.c``) around the design's own model.

    ``x(k+1) = A x(k) + B u(k)`` from ``x(0) = 0`` with the reference 1 on every first output
    of a window (``r[i] = (i % q == 0)``) and 0 elsewhere, as ``main.c`` does; what
    ``lagmpc codegen --target`` runs to measure the stack.

    Parameters
    ----------
    controller : PILController or CController
    steps : int

    Returns
    -------
    ndarray, shape (steps, n_u)
        The inputs.
    """
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"Parameter steps must be a positive integer, got {steps!r}")
    plant = controller.plant
    q = plant.C.shape[0]
    n_r = controller.Np * q if controller.preview else q
    r = (np.arange(n_r) % q == 0).astype(float)
    x = np.zeros(plant.A.shape[0])
    out = []
    for _ in range(steps):
        u = np.array(controller.step_u(x, r), dtype=float)
        out.append(u)
        x = plant.A @ x + plant.B @ u
    return np.array(out)

"""The full-system cross-check: the PIL firmware booted in QEMU (mps2-an386, semihosting).

QEMU runs the firmware from its reset vector -- the real boot path: the FPU enabled through
CPACR (without it the first floating-point instruction faults), ``.data``/``.bss``
initialisation, semihosting file I/O -- and its ``main`` replays a recorded sequence
(``pil_in.bin`` -> ``pil_out.bin``, see ``pil_main.c``). An instruction-counting TCG plugin
(``native/icount_plugin.c``, built with the system C compiler) counts every executed
instruction (``mode=insn``) between the two marker functions around each step. The unicorn
count of ``pil_step()`` equals QEMU's minus a constant: the markers' own returns and the two
calls between them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._native import native_library
from .elf import read_elf

__all__ = ["QEMU", "QemuRun", "find_qemu", "run_qemu"]

QEMU = "qemu-system-arm"
"""The system emulator (Debian: ``apt-get install qemu-system-arm``)."""
_MACHINE = "mps2-an386"  # Cortex-M4F, code at 0, RAM at 0x20000000


@dataclass(frozen=True)
class QemuRun:
    """What the firmware's replay in QEMU wrote.

    Attributes
    ----------
    codes : ndarray of int, shape (K,)
        The step's return codes.
    info : ndarray, shape (K,)
        The ``<prefix>_info`` records (fields status, fallback, iterations, n_active, clip).
    u : ndarray, shape (K, n_u)
        The inputs, in the step's floating-point type.
    instructions : ndarray of int, shape (K,), or None
        Instructions between the step markers (None when the plugin could not be built or
        loaded).
    stack_bytes : int
        The stack's high-water mark at the end of the run (boot, semihosting and steps).
    """

    codes: np.ndarray
    info: np.ndarray
    u: np.ndarray
    instructions: np.ndarray | None
    stack_bytes: int


def find_qemu() -> str | None:
    """``qemu-system-arm`` on the PATH, or ``None``."""
    return shutil.which(QEMU)


def run_qemu(elf: str | Path, X: np.ndarray, R: np.ndarray, *, n_u: int,
             precision: str = "single", count: bool = True, timeout: float = 300.0
             ) -> QemuRun:
    """Boot a PIL firmware in QEMU and replay the states ``X`` and references ``R``.

    Parameters
    ----------
    elf : path
        A Cortex-M4F firmware of :func:`~lagmpc.codegen.embedded.build_target`.
    X : ndarray, shape (K, n)
    R : ndarray, shape (K, NR)
        Per step the state and the reference as the step takes them (flattened windows in
        preview mode); converted to the step's floating-point type.
    n_u : int
        Inputs of the design.
    precision : {"single", "double"}
    count : bool
        Count instructions with the TCG plugin.
    timeout : float
        Seconds before QEMU is stopped.

    Raises
    ------
    FileNotFoundError
        ``qemu-system-arm`` is not installed.
    RuntimeError
        The firmware did not exit with 0 (fault: 3; an I/O failure: 2).
    """
    qemu = find_qemu()
    if qemu is None:
        raise FileNotFoundError(f"{QEMU} not found: apt-get install qemu-system-arm")
    real = np.dtype("<f4" if precision == "single" else "<f8")
    X = np.asarray(X, dtype=real)
    R = np.asarray(R, dtype=real).reshape(X.shape[0], -1)
    if X.ndim != 2:
        raise ValueError(f"Parameter X must have shape (K, n), got {X.shape}")
    info_t = np.dtype([("status", "<i4"), ("fallback", "<i4"), ("iterations", "<i4"),
                       ("n_active", "<i4"), ("clip", real)], align=True)
    info_size = info_t.itemsize  # the record: int32 code, the info struct, u (all packed)
    rec = np.dtype({"names": ["code", "info", "u"],
                    "formats": ["<i4", (np.void, info_size), (real, (n_u,))],
                    "offsets": [0, 4, 4 + info_size], "itemsize": 4 + info_size + n_u *
                    real.itemsize})
    sym = read_elf(elf).symbols
    plugin = native_library("icount_plugin.c", ("-D_POSIX_C_SOURCE=200809L",
                                                "-fvisibility=hidden")) if count else None
    with tempfile.TemporaryDirectory(prefix="lagmpc-qemu-") as d:
        with open(Path(d) / "pil_in.bin", "wb") as f:
            f.write(np.array([X.shape[0]], "<i4").tobytes())
            f.write(np.hstack([X, R]).tobytes())
        cmd = [qemu, "-M", _MACHINE, "-nographic", "-monitor", "none", "-serial", "none",
               "-semihosting-config", "enable=on,target=native", "-icount", "shift=0",
               "-kernel", str(Path(elf).resolve())]
        rfd = wfd = -1
        if plugin is not None:
            rfd, wfd = os.pipe()
            cmd += ["-plugin", f"{plugin},mode=insn,begin={sym['pil_mark_begin'][0]:#x},"
                               f"end={sym['pil_mark_end'][0]:#x},outfd={wfd}"]
        try:
            proc = subprocess.Popen(cmd, cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    pass_fds=(wfd,) if wfd >= 0 else ())
            if wfd >= 0:
                os.close(wfd)
                wfd = -1
                with os.fdopen(rfd, "r") as counts_f:
                    rfd = -1
                    lines = counts_f.read().split()
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise RuntimeError(f"QEMU did not finish within {timeout} s") from None
        finally:
            for fd in (rfd, wfd):
                if fd >= 0:
                    os.close(fd)
        if proc.returncode != 0:
            raise RuntimeError(f"the firmware exited with {proc.returncode} in QEMU:\n"
                               f"{out.decode(errors='replace')}{err.decode(errors='replace')}")
        raw = (Path(d) / "pil_out.bin").read_bytes()
    body, tail = raw[:-8], np.frombuffer(raw[-8:], "<u4")
    recs = np.frombuffer(body, rec)
    info = np.frombuffer(recs["info"].tobytes(), info_t)
    counts = None
    if plugin is not None:
        counts = np.array([int(v) for v in lines if v.isdigit()], np.int64)
    return QemuRun(recs["code"].astype(np.int64), info, recs["u"].copy(), counts,
                   int(tail[0]))

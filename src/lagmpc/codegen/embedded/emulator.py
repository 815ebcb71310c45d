"""A bare-metal Cortex-M firmware under unicorn, with exact instruction counts per call.

:class:`CortexM` loads an ELF built by :func:`~lagmpc.codegen.embedded.build_target` (code at
0, RAM at 0x20000000: QEMU mps2-an386's memory map), runs its reset handler up to ``main``
(FPU enable, ``.data`` copy, ``.bss`` clear, stack paint), and then calls any function with
:meth:`CortexM.call`, which returns ``r0`` and the exact number of instructions executed.

Counting method
---------------
A ``UC_HOOK_BLOCK`` callback adds, at the start of every executed translation block, the
number of instructions in it, decoded once per block from the Thumb-2 encoding (a halfword
whose top five bits are ``0b11101``, ``0b11110`` or ``0b11111`` starts a 32-bit instruction).
A block is straight-line code, so all its instructions execute, including the instructions
of an IT block whose condition fails (the core executes them as no-ops; QEMU's TCG plugin
counts them too). ``UC_HOOK_CODE`` is not used: unicorn skips it for condition-failed IT
instructions, so it undercounts (``collatz(27)``: 782 instead of 893). The callback is native C
(``native/blockcount.c``, built with the system C compiler on first use; about 250 M
instructions/s) or, without a C compiler, Python (about 8 M/s; same counts). The count of a
call starts at the callee's first instruction and ends with its return (the host's call
needs no instruction on the target). Unicorn instruments code when it translates it, so the
translation cache is flushed whenever the hooks change.

Notes
-----
Unicorn does not model CPACR (the FPU works even if the start-up forgot to enable it) nor
faults the way the core does; the QEMU run (:func:`~lagmpc.codegen.embedded.qemu.run_qemu`)
boots the same firmware as the full-system check.
"""

from __future__ import annotations

import ctypes
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._native import native_library
from .elf import ElfFile, read_elf

__all__ = ["FLASH", "RAM", "CortexM", "EmulationError", "Execution", "thumb_instructions"]

FLASH = (0x00000000, 4 << 20)
"""Base and size of the emulated flash (code and constants), bytes."""
RAM = (0x20000000, 4 << 20)
"""Base and size of the emulated RAM, bytes."""
_SYSTEM = (0xE0000000, 1 << 20)  # SCB, SysTick: plain memory (CPACR writes land here)
_RETURN = FLASH[0] + FLASH[1] - 0x10  # return address of host calls; emulation stops there
PAINT = 0xC5C5C5C5
"""The word the start-up paints the stack with (``STACK_PAINT`` in ``board.h``)."""
_CPUS = ("cortex-m4", "cortex-m7")
_COUNTERS = ("auto", "native", "python")


class EmulationError(RuntimeError):
    """The firmware faulted, ran away or did not return (the message holds the PC)."""


def thumb_instructions(code: bytes) -> int:
    """The number of Thumb-2 instructions in straight-line ``code`` (its length in bytes is
    even; a halfword whose top five bits are 0b11101, 0b11110 or 0b11111 starts a 32-bit
    instruction)."""
    n = i = 0
    end = len(code) - 1
    while i < end:
        hw = code[i] | (code[i + 1] << 8)
        i += 4 if (hw >> 11) in (0b11101, 0b11110, 0b11111) else 2
        n += 1
    return n


@dataclass(frozen=True)
class Execution:
    """One call on the emulated core.

    Attributes
    ----------
    value : int
        ``r0`` on return (unsigned 32-bit).
    instructions : int
        Instructions executed, exact.
    taken : int
        Blocks entered other than by falling through from the previous one (taken branches,
        calls and returns).
    read_words : int
        32-bit words of data read in the watched address range (0 if none is watched).
    blocks : ndarray of int, shape (n_blocks,)
        Identifiers of the translation blocks executed (stable for the emulator's life).
    addresses, sizes : ndarray of int, shape (n_blocks,)
        Their start addresses and byte sizes.
    executions : ndarray of int, shape (n_blocks,)
        How often each ran in the call.
    complete : bool
        Whether the per-block profile covers the whole call (the native table can fill up;
        the instruction count stays exact).
    """

    value: int
    instructions: int
    taken: int
    read_words: int
    blocks: np.ndarray
    addresses: np.ndarray
    sizes: np.ndarray
    executions: np.ndarray
    complete: bool


def _native_library() -> ctypes.CDLL | None:
    """``native/blockcount.c`` built with the system C compiler, or ``None`` without one."""
    lib = native_library("blockcount.c")
    return None if lib is None else ctypes.CDLL(str(lib))


class _Native:
    """The native block counter installed on one unicorn instance."""

    def __init__(self, uc: Any, lib: ctypes.CDLL, U: Any, watch: tuple[int, int] | None):
        from unicorn.unicorn_py3 import unicorn as uu

        uclib = uu.uclib
        handle = uc._uch  # noqa: SLF001 -- the engine handle (c_void_p) for the C hook
        for f, res in (("bc_sizeof", ctypes.c_size_t), ("bc_table_offset", ctypes.c_size_t),
                       ("bc_touched_offset", ctypes.c_size_t),
                       ("bc_entry_size", ctypes.c_size_t)):
            getattr(lib, f).restype = res
        if lib.bc_entry_size() != 32:
            raise RuntimeError("blockcount: unexpected entry layout")
        lib.bc_install.argtypes = [ctypes.c_void_p] * 3 + [ctypes.c_int] + [ctypes.c_void_p] * 2
        lib.bc_install_reads.argtypes = ([ctypes.c_void_p] * 2 + [ctypes.c_int, ctypes.c_uint64,
                                         ctypes.c_uint64] + [ctypes.c_void_p] * 2)
        lib.bc_begin.argtypes = [ctypes.c_void_p, ctypes.c_uint64]
        self.lib = lib
        self.buf = ctypes.create_string_buffer(lib.bc_sizeof())
        self.head = (ctypes.c_uint64 * 5).from_buffer(self.buf)
        self.head32 = (ctypes.c_uint32 * 4).from_buffer(self.buf, 40)
        self.touched = np.frombuffer(memoryview(self.buf), np.uint32, 65536,
                                     lib.bc_touched_offset())
        dt = np.dtype([("addr", "<u8"), ("execs", "<u8"), ("size", "<u4"), ("n", "<u4"),
                       ("epoch", "<u4"), ("used", "<u4")])
        self.table = np.frombuffer(memoryview(self.buf), dt, 65536, lib.bc_table_offset())
        addr = ctypes.cast(uclib.uc_hook_add, ctypes.c_void_p).value
        hh = ctypes.c_size_t(0)
        err = lib.bc_install(handle, addr, ctypes.cast(uclib.uc_mem_read, ctypes.c_void_p).value,
                             U.UC_HOOK_BLOCK, ctypes.addressof(self.buf), ctypes.byref(hh))
        if err:
            raise U.UcError(err)
        if watch is not None:
            err = lib.bc_install_reads(handle, addr, U.UC_HOOK_MEM_READ, watch[0], watch[1],
                                       ctypes.addressof(self.buf), ctypes.byref(hh))
            if err:
                raise U.UcError(err)

    def begin(self, start: int) -> None:
        self.lib.bc_begin(ctypes.addressof(self.buf), start)

    def result(self, value: int) -> Execution:
        n = int(self.head32[1])
        idx = self.touched[:n].astype(np.int64)
        t = self.table[idx]
        return Execution(value, int(self.head[0]), int(self.head[1]), int(self.head[4]), idx,
                         t["addr"].astype(np.int64), t["size"].astype(np.int64),
                         t["execs"].astype(np.int64), not bool(self.head32[3]))


class _Python:
    """The same counts from a Python block callback (no C compiler needed)."""

    def __init__(self, uc: Any, U: Any, watch: tuple[int, int] | None):
        self.ids: dict[tuple[int, int], tuple[int, int]] = {}  # (addr, size) -> (id, n)
        self.execs: dict[int, int] = {}
        self.state = [0, 0, 0, 0]  # count, taken, next, read words
        uc.hook_add(U.UC_HOOK_BLOCK, self._block)
        if watch is not None:
            uc.hook_add(U.UC_HOOK_MEM_READ, self._read, begin=watch[0], end=watch[1])

    def _block(self, uc: Any, address: int, size: int, _: Any) -> None:
        key = (address, size)
        e = self.ids.get(key)
        if e is None:
            e = self.ids[key] = (len(self.ids), thumb_instructions(bytes(uc.mem_read(*key))))
        s = self.state
        s[0] += e[1]
        if address != s[2]:
            s[1] += 1
        s[2] = address + size
        self.execs[e[0]] = self.execs.get(e[0], 0) + 1

    def _read(self, uc: Any, access: int, address: int, size: int, value: int, _: Any) -> None:
        self.state[3] += (size + 3) // 4

    def begin(self, start: int) -> None:
        self.state[:] = [0, 0, start, 0]
        self.execs.clear()

    def result(self, value: int) -> Execution:
        keys = {i: k for k, (i, _) in self.ids.items()}
        idx = np.fromiter(self.execs, np.int64, len(self.execs))
        return Execution(value, self.state[0], self.state[1], self.state[3], idx,
                         np.array([keys[i][0] for i in idx], np.int64),
                         np.array([keys[i][1] for i in idx], np.int64),
                         np.fromiter(self.execs.values(), np.int64, len(self.execs)), True)


class CortexM:
    """A Cortex-M4F (or M7) running a bare-metal ELF under unicorn.

    Parameters
    ----------
    elf : path or ElfFile
        A firmware of :func:`~lagmpc.codegen.embedded.build_target` (or
        :func:`~lagmpc.codegen.embedded.toolchain.compile_firmware`).
    cpu : {"cortex-m4", "cortex-m7"}
        Unicorn's CPU model.
    counter : {"auto", "native", "python"}
        The block callback (see the module notes); ``"auto"``: native when a C compiler is
        found, else Python.
    watch_reads : (int, int), optional
        Count the 32-bit data words read in this address range, inclusive (e.g.
        :data:`FLASH`, for the cycle model's flash wait states).

    Raises
    ------
    ImportError
        unicorn is not installed (``pip install 'lagmpc[embedded]'``).
    EmulationError
        The reset handler did not reach ``main``.
    """

    def __init__(self, elf: str | Path | ElfFile, *, cpu: str = "cortex-m4",
                 counter: str = "auto", watch_reads: tuple[int, int] | None = None) -> None:
        try:
            import unicorn as U  # noqa: N812 -- unicorn's own sample spelling
            import unicorn.arm_const as A  # noqa: N812
        except ImportError as exc:  # pragma: no cover - the extra is installed in the tests
            raise ImportError("the emulator needs unicorn: pip install 'lagmpc[embedded]'"
                              ) from exc
        if cpu not in _CPUS:
            raise ValueError(f"Parameter cpu must be one of {', '.join(_CPUS)}, got {cpu!r}")
        if counter not in _COUNTERS:
            raise ValueError(f"Parameter counter must be one of {', '.join(_COUNTERS)}, got "
                             f"{counter!r}")
        self.elf = elf if isinstance(elf, ElfFile) else read_elf(elf)
        self._U, self._A = U, A
        uc = U.Uc(U.UC_ARCH_ARM, U.UC_MODE_THUMB | U.UC_MODE_MCLASS)
        uc.ctl_set_cpu_model(A.UC_CPU_ARM_CORTEX_M4 if cpu == "cortex-m4"
                             else A.UC_CPU_ARM_CORTEX_M7)
        for base, size in (FLASH, RAM, _SYSTEM):
            uc.mem_map(base, size)
        for _, paddr, data in self.elf.segments:
            if not (FLASH[0] <= paddr < FLASH[0] + FLASH[1] - 0x100):
                raise ValueError(f"Parameter elf: a segment loads at {paddr:#x}, outside the "
                                 "emulated flash (link with the firmware's cortex_m.ld)")
            uc.mem_write(paddr, data)
        uc.mem_write(_RETURN, b"\x00\xbe\x00\xbe")  # bkpt 0 (never executed)
        self.uc = uc
        self.cpu = cpu
        self.stack_top = self.elf.address("__stack_top")
        self.stack_bottom = self.elf.address("__stack_bottom")
        sp, reset = struct.unpack("<II", bytes(uc.mem_read(0, 8)))
        uc.reg_write(A.UC_ARM_REG_SP, sp)
        self._start(reset | 1, self.elf.address("main"), 10_000_000, "the reset handler")
        lib = _native_library() if counter in ("auto", "native") else None
        if counter == "native" and lib is None:
            raise RuntimeError("the native counter needs a C compiler (set CC or install cc)")
        self._counter: _Native | _Python = (_Native(uc, lib, U, watch_reads) if lib is not None
                                            else _Python(uc, U, watch_reads))
        self.counter = "native" if lib is not None else "python"
        uc.ctl_flush_tb()  # type: ignore[attr-defined]  # instrument every block from now on

    # ------------------------------------------------------------------ memory
    def address(self, name: str) -> int:
        """The address of symbol ``name`` (functions without the Thumb bit)."""
        return self.elf.address(name)

    def write(self, address: int, data: bytes) -> None:
        """Write ``data`` to target memory."""
        self.uc.mem_write(address, bytes(data))

    def read(self, address: int, n: int) -> bytes:
        """Read ``n`` bytes of target memory."""
        return bytes(self.uc.mem_read(address, n))

    # ------------------------------------------------------------------ calls
    def _start(self, begin: int, until: int, limit: int, what: str) -> None:
        try:
            self.uc.emu_start(begin, until, count=limit)
        except self._U.UcError as exc:
            pc = self.uc.reg_read(self._A.UC_ARM_REG_PC)
            raise EmulationError(f"{what} stopped at pc={pc:#x}: {exc}") from exc
        pc = self.uc.reg_read(self._A.UC_ARM_REG_PC)
        if pc != until & ~1:
            raise EmulationError(f"{what} did not finish within {limit} instructions "
                                 f"(pc={pc:#x})")

    def call(self, func: str | int, *args: int, max_instructions: int = 2_000_000_000
             ) -> Execution:
        """Call ``func`` (a symbol or an address) with up to four integer or pointer
        arguments in ``r0``-``r3``, on a fresh stack at the top of RAM.

        Returns
        -------
        Execution
            ``r0`` and the exact instruction count of the call (see the module notes).

        Raises
        ------
        EmulationError
            The call faulted or did not return within ``max_instructions``.
        """
        if len(args) > 4:
            raise ValueError(f"Parameter args: at most 4 register arguments, got {len(args)}")
        A = self._A
        addr = self.address(func) if isinstance(func, str) else int(func) & ~1
        for reg, v in zip((A.UC_ARM_REG_R0, A.UC_ARM_REG_R1, A.UC_ARM_REG_R2, A.UC_ARM_REG_R3),
                          args, strict=False):
            self.uc.reg_write(reg, int(v) & 0xFFFFFFFF)
        self.uc.reg_write(A.UC_ARM_REG_SP, self.stack_top)
        self.uc.reg_write(A.UC_ARM_REG_LR, _RETURN | 1)
        self._counter.begin(addr)
        self._start(addr | 1, _RETURN, max_instructions,
                    f"{func if isinstance(func, str) else hex(addr)}()")
        return self._counter.result(int(self.uc.reg_read(A.UC_ARM_REG_R0)))

    # ------------------------------------------------------------------ stack
    def stack_used(self) -> int:
        """Bytes of stack ever used since the last paint (the start-up's, or
        :meth:`repaint_stack`): the painted words still intact are counted from the bottom."""
        data = np.frombuffer(self.read(self.stack_bottom, self.stack_top - self.stack_bottom),
                             "<u4")
        intact = np.flatnonzero(data != PAINT)
        return int(data.size - (intact[0] if intact.size else data.size)) * 4

    def repaint_stack(self) -> None:
        """Paint the whole stack again (the next :meth:`stack_used` measures from here)."""
        n = (self.stack_top - self.stack_bottom) // 4
        self.write(self.stack_bottom, struct.pack("<I", PAINT) * n)

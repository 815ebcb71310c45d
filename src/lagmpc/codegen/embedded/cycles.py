"""An ESTIMATE of Cortex-M4F cycles from exact instruction-class counts.

The counts are exact: the emulator (:class:`~lagmpc.codegen.embedded.emulator.CortexM`)
reports how often each translated block ran in a call, and each block is disassembled once
with capstone. The cycles are a model, not a measurement. Costs per instruction class, from
ARM's Cortex-M4 Technical Reference Manual (r0p1, table 3-1 "Cortex-M4 instruction set
summary" and the FPU chapter), at zero wait states:

=========  ======  ===============================================================
class      cycles  instructions
=========  ======  ===============================================================
alu        1       data processing, moves, compares, shifts, bit fields, IT, NOP
mul        1       MUL, MLA, MLS, SMULL, UMULL, SMLAL, UMLAL
div        12      SDIV, UDIV (2-12: the worst case is taken)
ld / st    2       LDR*, STR*, VLDR, VSTR; 1 when it follows another single load or
                   store (pipelined neighbours); LDRD/STRD 3 (2 pipelined)
ldm/stm    1 + N   LDM, STM, PUSH, POP, VLDM, VSTM, VPUSH, VPOP (N registers, a
                   double-precision register counts 2)
branch     1       B, BL, BX, BLX, CBZ, CBNZ, TBB, TBH; plus ``P`` per taken
                   branch
fp_1       1       VADD, VSUB, VMUL, VNMUL, VABS, VNEG, VCMP(E), VCVT, VMOV, VMRS
fp_mac     3       VMLA, VMLS, VNMLA, VNMLS, VFMA, VFMS, VFNMA, VFNMS
fp_div     14      VDIV, VSQRT
=========  ======  ===============================================================

- Taken branches: ``P`` = :data:`PIPELINE_REFILL` = 2 cycles (the TRM's range is 1-3) for
  every block entered other than by falling through (taken branches, calls, returns).
- Memory: the STM32F405 at 168 MHz has 5 flash wait states behind its ART accelerator
  (instruction cache, prefetch, 8-line data cache). **Assumption**: code fetch always hits
  ART (0 extra cycles). ``cycles`` assumes zero-wait data as well (constants in SRAM/CCM, or
  every data read hits ART's cache); ``cycles_flash`` adds :data:`FLASH_DATA_PENALTY` =
  5/4 cycle per 32-bit data word read from flash, i.e. every 128-bit line misses ART's data
  cache, as when streaming through matrices (pessimistic), when the reads were counted.
- Not modelled: bus contention, register-dependency and FPU pipeline stalls, interrupt
  latency, branch-target alignment, double precision (software floating point on the
  FPv4-SP counts as the integer instructions it executes).

The Cortex-M7 (dual issue, caches) is not modelled: its estimate is not given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .emulator import Execution

__all__ = ["CLASSES", "CLOCK_HZ", "CYCLES", "FLASH_DATA_PENALTY", "PIPELINE_REFILL",
           "CycleEstimate", "CycleModel", "classify"]

CLOCK_HZ = 168e6
"""Clock of the reference chip (STM32F405), Hz."""
PIPELINE_REFILL = 2
"""Cycles added per taken branch (TRM: 1-3)."""
FLASH_DATA_PENALTY = 5.0 / 4.0
"""Cycles added per 32-bit data word read from flash in ``cycles_flash`` (5 wait states per
128-bit line of 4 words, every line missing ART's data cache)."""
CLASSES = ("alu", "mul", "div", "ld", "st", "ldm/stm", "branch", "fp_1", "fp_mac", "fp_div")
"""Instruction classes, in the order of ``CycleEstimate.classes``."""
CYCLES = MappingProxyType({"alu": 1, "mul": 1, "div": 12, "branch": 1, "fp_1": 1, "fp_mac": 3,
                           "fp_div": 14})
"""Cycles of the classes with a fixed cost (loads, stores and multiple transfers are priced
by :func:`classify`)."""

_NAMES = {
    "fp_1": {"vadd", "vsub", "vmul", "vnmul", "vabs", "vneg", "vcmp", "vcmpe", "vcvt", "vcvtr",
             "vcvta", "vcvtn", "vcvtp", "vcvtm", "vcvtb", "vcvtt", "vmov", "vmrs", "vmsr",
             "vsel", "vmaxnm", "vminnm", "vrinta", "vrintn", "vrintp", "vrintm", "vrintr",
             "vrintx", "vrintz"},
    "fp_mac": {"vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"},
    "fp_div": {"vdiv", "vsqrt"},
    "mul": {"mul", "muls", "mla", "mls", "smull", "umull", "smlal", "umlal", "smulbb",
            "smlabb", "smmul", "smmla"},
    "div": {"sdiv", "udiv"},
    "branch": {"b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh"},
}
_CLASS_OF = {name: cls for cls, names in _NAMES.items() for name in names}
_LOAD = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrex", "ldrexb", "ldrexh", "ldrt", "vldr"}
_STORE = {"str", "strb", "strh", "strex", "strexb", "strexh", "strt", "vstr"}
_PAIR = {"ldrd", "strd"}
_MULTI = {"ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "push", "pop", "vldmia", "vldmdb",
          "vstmia", "vstmdb", "vpush", "vpop"}


@dataclass(frozen=True)
class CycleEstimate:
    """Estimated cycles of one call (see the module notes: an estimate, not a measurement).

    Attributes
    ----------
    instructions : int
        Instructions executed (exact).
    classes : mapping of str to int
        Instructions per class of :data:`CLASSES` (exact; they add up to ``instructions``).
    taken : int
        Taken branches, calls and returns (exact).
    cycles : float
        Estimated cycles with zero-wait memory.
    flash_words : int or None
        32-bit data words read from flash (exact), when counted.
    cycles_flash : float or None
        ``cycles`` plus the flash data penalty, when the reads were counted.
    """

    instructions: int
    classes: MappingProxyType[str, int]
    taken: int
    cycles: float
    flash_words: int | None = None
    cycles_flash: float | None = None
    clock_hz: float = field(default=CLOCK_HZ)

    @property
    def seconds(self) -> float:
        """``cycles`` at :attr:`clock_hz`, s."""
        return self.cycles / self.clock_hz

    def describe(self) -> str:
        """One line: instructions, classes, estimated cycles and time."""
        parts = " ".join(f"{k}={v}" for k, v in self.classes.items() if v)
        text = (f"{self.instructions} instructions [{parts}; taken {self.taken}] -> estimated "
                f"{self.cycles:.0f} cycles ({self.seconds * 1e6:.1f} µs at "
                f"{self.clock_hz / 1e6:.0f} MHz)")
        if self.cycles_flash is not None:
            text += (f", {self.cycles_flash:.0f} with constants read from flash "
                     f"({self.flash_words} words)")
        return text


def _disassembler() -> Any:
    try:
        import capstone
    except ImportError as exc:  # pragma: no cover - the extra is installed in the tests
        raise ImportError("the cycle model needs capstone: pip install 'lagmpc[embedded]'"
                          ) from exc
    md = capstone.Cs(capstone.CS_ARCH_ARM, capstone.CS_MODE_THUMB | capstone.CS_MODE_MCLASS)
    md.detail = True
    return md


def _registers(insn: Any, base_first: bool) -> int:
    import capstone

    regs = [o for o in insn.operands if o.type == capstone.arm.ARM_OP_REG]
    if base_first:
        regs = regs[1:]  # the base register of LDM/STM/VLDM/VSTM
    return max(1, sum(2 if insn.reg_name(o.reg).startswith("d") else 1 for o in regs))


def classify(code: bytes, address: int = 0, *, md: Any = None) -> tuple[np.ndarray, int]:
    """Instruction classes and estimated cycles of a straight-line block of Thumb-2 code.

    Parameters
    ----------
    code : bytes
        The block's bytes.
    address : int
        Its address (for the disassembler).

    Returns
    -------
    counts : ndarray of int, shape (len(CLASSES),)
        Instructions per class.
    cycles : int
        Their cycles without the taken-branch refill (added per execution by
        :class:`CycleModel`).

    Raises
    ------
    ValueError
        The bytes do not disassemble completely.
    """
    md = md or _disassembler()
    counts = np.zeros(len(CLASSES), np.int64)
    cycles = 0
    prev_mem = False
    used = 0
    for insn in md.disasm(code, address):
        used += insn.size
        name = insn.insn_name()
        cls = _CLASS_OF.get(name)
        mem = False
        if cls is not None:
            c = CYCLES[cls]
        elif name in _LOAD or name in _STORE:
            cls, c, mem = ("ld" if name in _LOAD else "st"), (1 if prev_mem else 2), True
        elif name in _PAIR:
            cls, c, mem = ("ld" if name == "ldrd" else "st"), (2 if prev_mem else 3), True
        elif name in _MULTI:
            cls = "ldm/stm"
            c = 1 + _registers(insn, name not in ("push", "pop", "vpush", "vpop"))
        else:
            cls, c = "alu", 1
        counts[CLASSES.index(cls)] += 1
        cycles += c
        prev_mem = mem
    if used != len(code):
        raise ValueError(f"Parameter code: only {used} of {len(code)} bytes at {address:#x} "
                         "disassemble as Thumb-2")
    return counts, cycles


class CycleModel:
    """Estimates of calls on one emulator (each block is classified once).

    Parameters
    ----------
    read : callable
        ``read(address, n) -> bytes`` of the emulator's memory.
    flash_reads : bool
        Whether the emulator counts the data words read from flash (``watch_reads``); then
        ``CycleEstimate.cycles_flash`` is given.
    """

    def __init__(self, read: Any, *, flash_reads: bool = False) -> None:
        self._read = read
        self._flash = bool(flash_reads)
        self._md = _disassembler()
        self._counts = np.zeros((0, len(CLASSES)), np.int64)
        self._cycles = np.zeros(0, np.int64)
        self._known = np.zeros(0, bool)

    def _grow(self, n: int) -> None:
        k = self._known.size
        if n > k:
            extra = max(n, 2 * k) - k
            self._counts = np.vstack([self._counts, np.zeros((extra, len(CLASSES)), np.int64)])
            self._cycles = np.concatenate([self._cycles, np.zeros(extra, np.int64)])
            self._known = np.concatenate([self._known, np.zeros(extra, bool)])

    def estimate(self, run: Execution) -> CycleEstimate | None:
        """The estimate of one call, or ``None`` if its block profile is incomplete."""
        if not run.complete:
            return None
        ids = run.blocks
        self._grow(int(ids.max(initial=-1)) + 1)
        for j in np.flatnonzero(~self._known[ids]):
            b = int(ids[j])
            code = self._read(int(run.addresses[j]), int(run.sizes[j]))
            self._counts[b], self._cycles[b] = classify(code, int(run.addresses[j]), md=self._md)
            self._known[b] = True
        ex = run.executions
        classes = ex @ self._counts[ids] if ids.size else np.zeros(len(CLASSES), np.int64)
        if int(classes.sum()) != run.instructions:
            raise RuntimeError(f"cycle model: {int(classes.sum())} classified instructions, "
                               f"{run.instructions} counted")
        cycles = float(ex @ self._cycles[ids]) + PIPELINE_REFILL * run.taken
        flash = run.read_words if self._flash else None
        return CycleEstimate(
            run.instructions, MappingProxyType(dict(zip(CLASSES, map(int, classes),
                                                        strict=True))),
            run.taken, cycles, flash,
            None if flash is None else cycles + FLASH_DATA_PENALTY * flash)

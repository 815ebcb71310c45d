"""Cross-compiling the generated step with a minimal firmware (:func:`build_target`)."""

from __future__ import annotations

import os
import shutil
import string
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..._version import __version__
from ..build import BuildError, find_compiler
from ..generator import GeneratedCode
from .elf import ElfSizes, read_elf

__all__ = ["CROSS_COMPILER", "INSTALL_HINT", "TARGETS", "Target", "TargetBuild", "build_target",
           "compile_firmware", "find_cross_compiler", "firmware_flags"]

CROSS_COMPILER = "arm-none-eabi-gcc"
"""The cross compiler of the Cortex-M targets (``$LAGMPC_ARM_CC`` overrides it)."""

INSTALL_HINT = ("install the Arm GNU toolchain and newlib: apt-get install gcc-arm-none-eabi "
                "libnewlib-arm-none-eabi (QEMU cross-check: qemu-system-arm; the emulator: "
                "pip install 'lagmpc[embedded]')")
"""How to get the cross toolchain (Debian/Ubuntu package names)."""

WARNING_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
"""The warning and language flags of every target build (the host library's
:data:`lagmpc.codegen.build.STRICT_FLAGS` without the optimisation level)."""

OPTIMISATION = "-O2"
"""Optimisation level of every target build (the host library's)."""


@dataclass(frozen=True)
class Target:
    """A processor the generated step is built for.

    Attributes
    ----------
    name : str
        ``"cortex-m4f"``, ``"cortex-m7"`` or ``"host"``.
    arch_flags : tuple of str
        The ``-mcpu``/``-mfpu`` flags (empty for the host).
    description : str
        The chip it stands for and the emulation that runs it.
    emulated : bool
        Whether the firmware runs under the emulator (:class:`~.emulator.CortexM`).
    """

    name: str
    arch_flags: tuple[str, ...]
    description: str
    emulated: bool

    @property
    def bare_metal(self) -> bool:
        """Whether it is a Cortex-M built with the cross compiler and the firmware."""
        return bool(self.arch_flags)


TARGETS: dict[str, Target] = {
    "cortex-m4f": Target("cortex-m4f", ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                                        "-mfpu=fpv4-sp-d16"),
                         "Cortex-M4F with the single-precision FPv4-SP (e.g. STM32F405 at "
                         "168 MHz); emulated as QEMU's mps2-an386 memory map", True),
    "cortex-m7": Target("cortex-m7", ("-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard",
                                      "-mfpu=fpv5-d16"),
                        "Cortex-M7 with the double-precision FPv5 (e.g. STM32H7); built and "
                        "sized, emulated with unicorn's Cortex-M7 model (no cycle model)", True),
    "host": Target("host", (), "this machine's C compiler (the library's objects and the "
                              "example; no firmware)", False),
}
"""The targets of :func:`build_target`."""


@dataclass(frozen=True)
class TargetBuild:
    """A built firmware (or, for the host, the library's objects) and its sizes.

    Attributes
    ----------
    target : Target
    elf : Path
        The firmware ELF (host: the library's relocatable object).
    sizes : ElfSizes
        Section sizes from the ELF: flash = text + data, static RAM = data + bss.
    flags : tuple of str
        Every compiler flag used.
    compiler : str
        The compiler's first ``--version`` line.
    prefix : str
        The generated code's C prefix.
    """

    target: Target
    elf: Path
    sizes: ElfSizes
    flags: tuple[str, ...]
    compiler: str
    prefix: str

    def ram_bytes(self, stack_bytes: int) -> int:
        """RAM used: ``data + bss`` plus a measured stack high-water mark, bytes."""
        return self.sizes.static_ram + int(stack_bytes)


def find_cross_compiler() -> str | None:
    """``$LAGMPC_ARM_CC`` if set, else ``arm-none-eabi-gcc`` on the PATH, else ``None``."""
    return shutil.which(os.environ.get("LAGMPC_ARM_CC") or CROSS_COMPILER)


def firmware_flags(target: str | Target, precision: str) -> tuple[str, ...]:
    """The compiler flags of a target build: architecture, :data:`WARNING_FLAGS`,
    :data:`OPTIMISATION`, ``-Wdouble-promotion`` in single precision, and (bare metal)
    function/data sections for the linker's garbage collection and debug information."""
    t = _target(target)
    if precision not in ("single", "double"):
        raise ValueError(f"Parameter precision must be 'double' or 'single', got {precision!r}")
    flags = [*t.arch_flags, OPTIMISATION, *WARNING_FLAGS]
    if precision == "single":
        flags.append("-Wdouble-promotion")
    if t.bare_metal:
        flags += ["-ffunction-sections", "-fdata-sections", "-g"]
    return tuple(flags)


def _target(target: str | Target) -> Target:
    if isinstance(target, Target):
        return target
    if target not in TARGETS:
        raise ValueError(f"Parameter target must be one of {', '.join(TARGETS)}, got {target!r}")
    return TARGETS[target]


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}")


def compiler_version(cc: str) -> str:
    """The first line of ``cc --version`` (``cc`` itself if it prints none)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True,
                             check=False).stdout
    except OSError:
        return cc
    return out.splitlines()[0] if out else cc


def _support_files(out: Path) -> Any:
    """Write the start-up, board header and linker script into ``out``; returns the
    package's firmware folder (its templates)."""
    out.mkdir(parents=True, exist_ok=True)
    fw = resources.files("lagmpc.codegen.embedded").joinpath("firmware")
    for name in ("startup.c", "board.h", "cortex_m.ld"):
        (out / name).write_text(fw.joinpath(name).read_text("utf-8"), "utf-8")
    return fw


def firmware_dir(out: Path, prefix: str, *, control: bool = False) -> Path:
    """Write the firmware sources (start-up, board header, linker script, the rendered
    ``pil_main.c`` and, with ``control``, ``pil_control.c`` for the whole flight controller)
    into ``out``; returns it."""
    fw = _support_files(out)
    # with the flight controller, main's step runs on the controller's own step workspace
    # (one copy in RAM, not two)
    ws_decl = (f'#include "{prefix}_control.h"\n\nextern {prefix}_controller pil_c;\n'
               f"#define pil_ws (pil_c.step) /* the flight controller's step workspace */"
               if control else f"{prefix}_workspace pil_ws;")
    for name in ("pil_main", "pil_control") if control else ("pil_main",):
        text = string.Template(fw.joinpath(f"{name}.c.in").read_text("utf-8")).substitute(
            P=prefix, PU=prefix.upper(), version=__version__, ws_decl=ws_decl)
        (out / f"{name}.c").write_text(text, "utf-8")
    return out


def compile_firmware(sources: Sequence[str | Path], out: str | Path, *,
                     target: str | Target = "cortex-m4f", precision: str = "single",
                     include: Sequence[str | Path] = (), extra_flags: Sequence[str] = (),
                     stack_bytes: int = 0x4000) -> tuple[Path, tuple[str, ...], str]:
    """Compile and link bare-metal sources with the firmware's start-up and linker script.

    Parameters
    ----------
    sources : sequence of path
        C (or assembly) sources besides ``startup.c``, which is added.
    out : path
        The ELF to write; the firmware files are written beside it (``<out>.fw/``).
    target : str or Target
        A bare-metal target of :data:`TARGETS`.
    precision : {"single", "double"}
        Adds ``-Wdouble-promotion`` in single precision (:func:`firmware_flags`).
    include : sequence of path
        Extra include directories.
    extra_flags : sequence of str
        Appended to the compiler flags (e.g. ``-DNAME=VALUE``).
    stack_bytes : int
        Size of the stack at the top of RAM.

    Returns
    -------
    elf : Path
    flags : tuple of str
    compiler : str
        The compiler's version line.

    Raises
    ------
    BuildError
        No cross compiler (the message says how to install it), or it failed.
    """
    t = _target(target)
    if not t.bare_metal:
        raise ValueError(f"Parameter target must be a bare-metal target, got {t.name!r}")
    if not isinstance(stack_bytes, int) or stack_bytes < 1024 or stack_bytes % 8:
        raise ValueError(f"Parameter stack_bytes must be a multiple of 8 of at least 1024, got "
                         f"{stack_bytes!r}")
    cc = find_cross_compiler()
    if cc is None:
        raise BuildError(f"{CROSS_COMPILER} not found: {INSTALL_HINT}")
    elf = Path(out)
    fw = elf.parent / f"{elf.name}.fw"
    _support_files(fw)  # (the rendered mains among the sources are left as they are)
    flags = (*firmware_flags(t, precision), *extra_flags)
    link = ("-T", str(fw / "cortex_m.ld"), f"-Wl,--defsym=STACK_SIZE={stack_bytes}",
            "-nostartfiles", "--specs=nosys.specs", "-Wl,--gc-sections",
            f"-Wl,-Map={elf}.map")
    incs = [f"-I{fw}", *(f"-I{p}" for p in include)]
    _run([cc, *flags, *incs, str(fw / "startup.c"), *(str(s) for s in sources), *link,
          "-lm", "-o", str(elf)])
    return elf, (*flags, *link), compiler_version(cc)


def build_target(code: GeneratedCode, target: str = "cortex-m4f", *,
                 out: str | Path | None = None, extra_flags: Sequence[str] = ()
                 ) -> TargetBuild:
    """Build generated code for a target and read its sizes from the ELF.

    For a Cortex-M the generated library is cross-compiled with ``arm-none-eabi-gcc`` and
    linked with a minimal firmware -- the start-up code (vector table, FPU enable through
    CPACR, ``.data``/``.bss`` initialisation, stack painting), a linker script and the
    processor-in-the-loop ``pil_main.c`` -- with the flags of
    :func:`~lagmpc.codegen.embedded.toolchain.firmware_flags`
    (``-std=c99 -Wall -Wextra -Wpedantic -Werror``, ``-Wdouble-promotion`` in single
    precision, ``-O2``). For ``"host"`` the library is compiled into a relocatable object
    with the system compiler and the same warning flags (the sizes are the host's).

    Parameters
    ----------
    code : GeneratedCode
        What :func:`lagmpc.codegen.generate` wrote.
    target : {"cortex-m4f", "cortex-m7", "host"}
    out : path, optional
        The ELF (default ``<out_dir>/<prefix>_<target>.elf``, host ``<prefix>_host.o``).
    extra_flags : sequence of str
        Appended to the compiler flags.

    Returns
    -------
    TargetBuild
        Flash is ``text + data`` and static RAM ``data + bss``; the stack's high-water mark
        is measured by running the firmware (:attr:`lagmpc.codegen.PILController.stack_bytes`).

    Raises
    ------
    BuildError
        The compiler is missing (the message says how to install it) or reported an error
        (warnings are errors).

    Examples
    --------
    >>> code = generate(mpc, "gen", precision="single")  # doctest: +SKIP
    >>> build_target(code, "cortex-m4f").sizes.flash  # doctest: +SKIP
    """
    if not isinstance(code, GeneratedCode):
        raise TypeError(f"Parameter code must be a GeneratedCode, got {type(code).__name__}")
    t = _target(target)
    if t.bare_metal:
        elf = Path(out) if out is not None else code.out_dir / f"{code.prefix}_{t.name}.elf"
        control = "control_header" in code.files  # the whole flight controller too
        fwd = firmware_dir(elf.parent / f"{elf.name}.fw", code.prefix, control=control)
        mains = [fwd / "pil_main.c", *([fwd / "pil_control.c"] if control else [])]
        path, flags, version = compile_firmware(
            [*mains, *code.sources], elf, target=t, precision=code.precision,
            include=[code.out_dir], extra_flags=extra_flags)
        return TargetBuild(t, path, read_elf(path).sizes, flags, version, code.prefix)
    cc = find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    obj = Path(out) if out is not None else code.out_dir / f"{code.prefix}_host.o"
    flags = (*firmware_flags(t, code.precision), *extra_flags)
    _run([cc, *flags, "-r", "-nostdlib", "-o", str(obj), *(str(s) for s in code.sources)])
    # the example links too (the library is complete with libm alone)
    _run([cc, *flags, "-o", str(code.out_dir / "example_host"), str(code.files["example"]),
          *(str(s) for s in code.sources), "-lm"])
    return TargetBuild(t, obj, read_elf(obj).sizes, flags, compiler_version(cc), code.prefix)


"""Compiling generated code with the system C compiler."""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from .generator import GeneratedCode

__all__ = ["STRICT_FLAGS", "BuildError", "build_executable", "build_shared", "find_compiler"]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2")
"""The flags the generated library is tested to compile cleanly with."""


class BuildError(RuntimeError):
    """The C compiler is missing or failed (the message holds its output)."""


def find_compiler() -> str | None:
    """The C compiler: ``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    cands = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for c in cands:
        path = shutil.which(c)
        if path:
            return path
    return None


def _run(cmd: list[str]) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise BuildError(f"{' '.join(cmd)} failed:\n{proc.stdout}{proc.stderr}")


def _compiler() -> str:
    cc = find_compiler()
    if cc is None:
        raise BuildError("no C compiler found (set CC or install cc/gcc/clang)")
    return cc


def build_shared(code: GeneratedCode, *, out: str | Path | None = None,
                 flags: Sequence[str] = (*STRICT_FLAGS, "-fPIC")) -> Path:
    """Compile the library into a shared object; returns its path.

    Parameters
    ----------
    code : GeneratedCode
    out : path, optional
        The shared object (default ``lib<prefix>.so`` next to the sources).
    flags : sequence of str
        Compiler flags (default the strict C99 flags plus ``-fPIC``).

    Raises
    ------
    BuildError
        No compiler, or it reported an error.
    """
    path = Path(out) if out is not None else code.out_dir / f"lib{code.prefix}.so"
    _run([_compiler(), *flags, "-shared", "-o", str(path),
          *(str(s) for s in code.sources), "-lm"])
    return path


def build_executable(code: GeneratedCode, main: str = "bench", *,
                     out: str | Path | None = None,
                     flags: Sequence[str] = STRICT_FLAGS) -> Path:
    """Compile ``main.c`` (``main="example"``) or ``bench_main.c`` (``"bench"``) with the
    library into an executable; returns its path."""
    if main not in ("bench", "example"):
        raise ValueError(f"Parameter main must be 'bench' or 'example', got {main!r}")
    src = code.files[main]
    path = Path(out) if out is not None else code.out_dir / src.stem
    _run([_compiler(), *flags, "-o", str(path), str(src),
          *(str(s) for s in code.sources), "-lm"])
    return path

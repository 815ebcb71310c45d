"""Building the native helpers (``native/*.c``) with the system C compiler, cached by hash."""

from __future__ import annotations

import hashlib
import os
import subprocess
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from ..binding import default_cache_dir
from ..build import find_compiler

__all__ = ["native_library"]


def native_library(source: str, flags: Sequence[str] = ()) -> Path | None:
    """``native/<source>`` built into a shared object in the cache (keyed by the hash of the
    source and the flags); ``None`` without a C compiler or if it fails."""
    text = resources.files("lagmpc.codegen.embedded").joinpath("native", source).read_bytes()
    key = hashlib.sha256(text + repr(tuple(flags)).encode()).hexdigest()[:16]
    lib = default_cache_dir() / f"{Path(source).stem}-{key}.so"
    if lib.is_file():
        return lib
    cc = find_compiler()
    if cc is None:
        return None
    lib.parent.mkdir(parents=True, exist_ok=True)
    c_file = lib.with_suffix(".c")
    c_file.write_bytes(text)
    tmp = lib.with_name(f"{lib.name}.{os.getpid()}.tmp")
    proc = subprocess.run([cc, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fPIC",
                           "-shared", *flags, str(c_file), "-o", str(tmp)],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        return None
    tmp.replace(lib)
    return lib

"""Shared helpers of the embedded tests (markers saying how to install what is missing)."""

import importlib.util

import pytest

from lagmpc.codegen import find_compiler
from lagmpc.codegen.embedded import INSTALL_HINT, find_cross_compiler

HAVE_EMULATOR = all(importlib.util.find_spec(m) is not None for m in ("unicorn", "capstone"))

needs_toolchain = pytest.mark.skipif(find_cross_compiler() is None,
                                     reason=f"no arm-none-eabi-gcc: {INSTALL_HINT}")
needs_emulator = pytest.mark.skipif(
    not HAVE_EMULATOR or find_cross_compiler() is None or find_compiler() is None,
    reason=f"needs unicorn, capstone, arm-none-eabi-gcc and a host C compiler: {INSTALL_HINT}")

TIGHT = ["duration=8.0"]
"""fast-circle for 8 s: input-rate and soft tilt limits bind (274 rows)."""

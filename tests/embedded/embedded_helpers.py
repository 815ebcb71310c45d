"""Shared helpers of the embedded tests (markers saying how to install what is missing)."""

import importlib.util

import numpy as np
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


class Recorder:
    """A controller wrapper recording the arguments of every step."""

    def __init__(self, ctrl):
        self.ctrl, self.X, self.R = ctrl, [], []
        self.plant, self.preview, self.Np = ctrl.plant, ctrl.preview, ctrl.Np

    @property
    def u_prev(self):
        return self.ctrl.u_prev

    def step(self, x, r):
        self.X.append(np.array(x, dtype=float))
        self.R.append(np.array(r, dtype=float))
        return self.ctrl.step(x, r)

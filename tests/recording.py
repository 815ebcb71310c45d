"""A controller wrapper for the tests: it records the closed-loop states and the references
exactly as the wrapped controller received them (to replay them through another step)."""

from __future__ import annotations

from typing import Any

import numpy as np


class Recorder:
    """``ctrl`` with the arguments of every step recorded in ``X`` and ``R``."""

    def __init__(self, ctrl: Any) -> None:
        self.ctrl: Any = ctrl
        self.X: list[np.ndarray] = []
        self.R: list[np.ndarray] = []
        self.plant, self.preview, self.Np = ctrl.plant, ctrl.preview, ctrl.Np

    @property
    def u_prev(self) -> Any:
        return self.ctrl.u_prev

    def step(self, x: Any, r: Any) -> Any:
        self.X.append(np.array(x, dtype=float))
        self.R.append(np.array(r, dtype=float))
        return self.ctrl.step(x, r)

"""Discrete filters of the INDI and L1 baselines (numpy only)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg

from lagmpc.validation import FloatArray

__all__ = ["SecondOrderLowPass", "first_order_coefficient"]


class SecondOrderLowPass:
    """The low-pass ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` on every channel of a signal.

    Discretised exactly for an input that varies linearly between samples (first-order hold),
    at each call's time step, so a ramp is followed with the exact slope after the transient.
    It returns the filtered signal and its derivative (the filter's second state): a filtered
    gyro gives the angular acceleration without a separate difference.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s.
    zeta : float
        Damping ratio.
    """

    def __init__(self, wn: float, zeta: float) -> None:
        if not (math.isfinite(float(wn)) and float(wn) > 0):
            raise ValueError(f"Parameter wn must be > 0 (rad/s), got {wn!r}")
        if not (math.isfinite(float(zeta)) and float(zeta) > 0):
            raise ValueError(f"Parameter zeta must be > 0, got {zeta!r}")
        self.wn, self.zeta = float(wn), float(zeta)
        self._cache: dict[float, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self.reset()

    def _discrete(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        key = round(dt, 12)
        if key not in self._cache:
            wn, z = self.wn, self.zeta
            Mc = np.array([[0.0, 1.0, 0.0, 0.0], [-wn * wn, -2.0 * z * wn, wn * wn, 0.0],
                           [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
            E = scipy.linalg.expm(Mc * dt)
            self._cache[key] = (E[:2, :2], E[:2, 2], E[:2, 3])
        return self._cache[key]

    def reset(self, u0: Any = None) -> None:
        """Start at rest at the value ``u0`` (shape (n,)); ``None``: at the first input."""
        if u0 is None:
            self.y: FloatArray | None = None
            self.y_dot: FloatArray | None = None
            return
        self.y = np.array(u0, dtype=float)
        self.y_dot = np.zeros_like(self.y)
        self._u_prev = self.y.copy()

    def step(self, u: Any, dt: float) -> tuple[FloatArray, FloatArray]:
        """Advance by ``dt`` (s) to the input sample ``u`` (shape (n,), interpolated linearly
        from the previous one); ``dt <= 0`` leaves the state as it is.

        Returns
        -------
        y, y_dot : ndarray, shape (n,)
            The filtered value and its derivative (units of ``u`` and ``u``/s).
        """
        u = np.asarray(u, dtype=float)
        if self.y is None or self.y_dot is None:
            self.reset(u)
            return u.copy(), np.zeros_like(u)
        if dt > 0.0:
            Ad, B0, B1 = self._discrete(dt)
            X = np.vstack([self.y, self.y_dot])
            X = Ad @ X + np.outer(B0, self._u_prev) + np.outer(B1, (u - self._u_prev) / dt)
            self.y, self.y_dot = X[0], X[1]
            self._u_prev = u.copy()
        return self.y.copy(), self.y_dot.copy()


def first_order_coefficient(cutoff: float, dt: float) -> float:
    """``a = exp(-cutoff dt)`` of the low-pass ``y_k = a y_{k-1} + (1 - a) u_k`` (cutoff in
    rad/s, ``dt`` in s)."""
    return float(np.exp(-float(cutoff) * float(dt)))

"""L1 adaptive augmentation of geometric control (Wu et al., "L1Quad", 2023).

The adaptive element's model (RotorPy frames, z up):

    v' = -g e3 + R (e3 (f + s_f) + e1 s_1 + e2 s_2) / m
    W' = J^-1 (-W x J W + M + s_M)

``s_m = [s_f, s_M]`` (4,) is the matched uncertainty (thrust and moments, which the inputs can
cancel) and ``s_um = [s_1, s_2]`` the unmatched one (forces along body x and y). Every step of
length ``Ts``:

1. state predictor (Euler, from the previous sample's ``z, R, u`` and estimate):
   ``z_hat += Ts (model(z, R, u + s_hat) + As (z_hat - z))`` with ``z = [v, W]``;
2. piecewise-constant adaptation ``s_hat = -Bbar(R)^-1 Phi^-1 exp(As Ts) z_tilde`` with
   ``Phi = As^-1 (exp(As Ts) - I)``;
3. low-pass ``C(s)``: one first-order stage on the thrust channel, two in cascade on the
   moments; ``u_ad = -C(s) s_m_hat``;
4. ``u = u_baseline + u_ad`` (the unmatched part is estimated, not compensated).

With this law the estimate settles at ``exp(As Ts) sigma`` and the prediction error at
``-Phi Bbar sigma = O(Ts)``; the predictor is fed the commanded (not the saturated) ``u``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ._so3 import E3, cross
from .filters import first_order_coefficient
from .geometric import GeometricController, GeometricGains, PositionCommand

__all__ = ["L1GeometricController", "L1Params"]


@dataclass(frozen=True)
class L1Params:
    """Parameters of the L1 adaptive element.

    Parameters
    ----------
    as_v, as_w : float
        Diagonal Hurwitz gains of the predictor for ``v`` and ``W``, 1/s (< 0).
    cutoff_thrust : float
        Thrust-channel low-pass cutoff, rad/s.
    cutoff_moment1, cutoff_moment2 : float
        The two cascaded moment-channel cutoffs, rad/s.
    """

    as_v: float
    as_w: float
    cutoff_thrust: float
    cutoff_moment1: float
    cutoff_moment2: float

    def __post_init__(self) -> None:
        for name in ("as_v", "as_w"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v < 0):
                raise ValueError(f"Parameter {name} must be < 0 (Hurwitz, 1/s), got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("cutoff_thrust", "cutoff_moment1", "cutoff_moment2"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Parameter {name} must be > 0 (rad/s), got {v!r}")
            object.__setattr__(self, name, v)

    @classmethod
    def benchmark(cls) -> L1Params:
        """AdaptiveQuadBench's ``L1_GeoControl``: ``As = -1``, every cutoff 500 rad/s (at
        100 Hz almost no filtering)."""
        return cls(-1.0, -1.0, 500.0, 500.0, 500.0)

    @classmethod
    def l1quad_sitl(cls) -> L1Params:
        """The L1Quad authors' ArduPilot SITL defaults: ``As_v = -5``, ``As_W = -10``,
        cutoffs 10 / 10 / 2 rad/s."""
        return cls(-5.0, -10.0, 10.0, 10.0, 2.0)


class L1GeometricController(GeometricController):
    """Lee's geometric controller with the L1 adaptive augmentation.

    Parameters
    ----------
    quad_params : mapping
        The RotorPy vehicle the controller believes.
    gains : GeometricGains, optional
        Baseline gains (default: the benchmark's).
    l1 : L1Params, optional
        Default :meth:`L1Params.benchmark`.

    Attributes
    ----------
    sigma_m_hat : ndarray, shape (4,)
        Matched estimate ``[N, N m, N m, N m]``.
    sigma_um_hat : ndarray, shape (2,)
        Unmatched estimate along body x and y, N.
    z_tilde : ndarray, shape (6,)
        Prediction error ``z_hat - z`` (m/s, rad/s).
    u_ad : ndarray, shape (4,)
        The adaptive input added to ``[f, M]``.
    """

    def __init__(self, quad_params: Mapping[str, Any], *, gains: GeometricGains | None = None,
                 l1: L1Params | None = None) -> None:
        l1 = L1Params.benchmark() if l1 is None else l1
        if not isinstance(l1, L1Params):
            raise TypeError(f"Parameter l1 must be an L1Params or None, got {type(l1).__name__}")
        self.l1 = l1
        super().__init__(quad_params, gains=gains)

    def reset(self) -> None:
        """Forget the predictor, the estimates and the filter states."""
        super().reset()
        self._prev: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        self.z_hat: FloatArray | None = None
        self.z_tilde = np.zeros(6)
        self.sigma_m_hat = np.zeros(4)
        self.sigma_um_hat = np.zeros(2)
        self._lpf_thrust = 0.0
        self._lpf_m1 = np.zeros(3)
        self._lpf_m2 = np.zeros(3)
        self.u_ad = np.zeros(4)

    def _predict(self, Ts: float, z_hat: FloatArray) -> FloatArray:
        """The predictor propagated over ``Ts`` from the previous sample."""
        if self._prev is None:
            return z_hat
        m, J, Jinv, g = self.model.mass, self.model.inertia, self.model.inv_inertia, self.model.g
        v, w, R, u = self._prev
        s_m, s_um = self.sigma_m_hat, self.sigma_um_hat
        force_b = np.array([s_um[0], s_um[1], u[0] + s_m[0]])
        v_dot = -g * E3 + R @ force_b / m + self.l1.as_v * (z_hat[:3] - v)
        w_dot = Jinv @ (-cross(w, J @ w) + u[1:] + s_m[1:]) + self.l1.as_w * (z_hat[3:] - w)
        return z_hat + Ts * np.concatenate([v_dot, w_dot])

    def _adaptation(self, Ts: float, R: FloatArray) -> None:
        """The piecewise-constant law: the estimates from the prediction error."""
        gains = []
        for a in (self.l1.as_v, self.l1.as_w):
            e = math.exp(a * Ts)
            gains.append(a * e / (e - 1.0))  # Phi^-1 exp(As Ts), a scalar per block
        mu_v = gains[0] * self.z_tilde[:3]
        mu_w = gains[1] * self.z_tilde[3:]
        force_b = -self.model.mass * (R.T @ mu_v)  # Bbar^-1 on the v block
        self.sigma_m_hat = np.concatenate([[force_b[2]], -self.model.inertia @ mu_w])
        self.sigma_um_hat = force_b[:2].copy()

    def _filter(self, Ts: float) -> FloatArray:
        """``u_ad = -C(s) s_m_hat``, shape (4,)."""
        a_f = first_order_coefficient(self.l1.cutoff_thrust, Ts)
        a_1 = first_order_coefficient(self.l1.cutoff_moment1, Ts)
        a_2 = first_order_coefficient(self.l1.cutoff_moment2, Ts)
        self._lpf_thrust = a_f * self._lpf_thrust + (1.0 - a_f) * float(self.sigma_m_hat[0])
        self._lpf_m1 = a_1 * self._lpf_m1 + (1.0 - a_1) * self.sigma_m_hat[1:]
        self._lpf_m2 = a_2 * self._lpf_m2 + (1.0 - a_2) * self._lpf_m1
        return -np.concatenate([[self._lpf_thrust], self._lpf_m2])

    def _augment(self, dt: float, f: float, M: FloatArray, v: FloatArray, R: FloatArray,
                 w: FloatArray, pos: PositionCommand, eR: FloatArray, eW: FloatArray
                 ) -> tuple[float, FloatArray]:
        z = np.concatenate([v, w])
        if self.z_hat is None:
            self.z_hat = z.copy()
        elif self._prev is not None and dt > 0.0:
            self.z_hat = self._predict(dt, self.z_hat)
            self.z_tilde = self.z_hat - z
            self._adaptation(dt, R)
            self.u_ad = self._filter(dt)
        u = np.array([f, M[0], M[1], M[2]]) + self.u_ad
        self._prev = (v.copy(), w.copy(), R.copy(), u.copy())
        self.last.update(sigma_m_hat=self.sigma_m_hat.copy(),
                         sigma_um_hat=self.sigma_um_hat.copy(), z_tilde=self.z_tilde.copy(),
                         u_ad=self.u_ad.copy())
        return float(u[0]), u[1:]

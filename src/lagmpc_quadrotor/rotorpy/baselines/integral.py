"""Geometric control with integral action (Goodarzi, Lee, Lee, JDSMC 2015).

With the basis functions ``W_x = W_R = I`` (a constant unknown force and moment), the paper's
adaptive laws are integral terms:

    theta_x' = gamma_x Proj(e_v + c1 e_x),   |theta_x| <= B_theta
    theta_R' = gamma_R (e_W + c2 e_R)

``theta_x`` (N, world) is subtracted from Lee's desired force ``A`` (so it tilts the attitude
command too) and ``theta_R`` (N m, body) from the moment. ``Proj`` is the paper's projection
onto the ball ``|theta| <= B_theta``: on the boundary, with the update pointing outwards, only
its tangential part is kept (the anti-windup).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from .geometric import (
    BENCH_INERTIA,
    BENCH_MASS,
    GeometricController,
    GeometricGains,
    PositionCommand,
)

__all__ = ["GeometricIntegralController", "c1_bound", "c2_bound", "project"]


def c1_bound(mass: float, kx: FloatArray, kv: FloatArray) -> float:
    """The largest admissible ``c1`` (1/s) of the translational Lyapunov function.

    ``V1 = kx |ex|^2 / 2 + m |ev|^2 / 2 + c1 m ex . ev`` is positive definite with a negative
    definite derivative for ``c1 < min(sqrt(kx / m), 4 kx kv / (kv^2 + 4 m kx))`` (per axis;
    the most restrictive axis is returned).
    """
    b = np.minimum(np.sqrt(kx / mass), 4.0 * kx * kv / (kv ** 2 + 4.0 * mass * kx))
    return float(np.min(b))


def c2_bound(inertia: FloatArray, kR: FloatArray, kW: FloatArray) -> float:
    """The largest admissible ``c2`` (1/s) of the rotational Lyapunov function.

    ``V2 = eW . J eW / 2 + kR Psi + c2 eR . J eW`` gives
    ``c2 < min(sqrt(kR lmin) / lmax, 4 kR kW / (kW^2 + 4 kR lmax))`` with ``lmin, lmax`` the
    extreme eigenvalues of ``J`` (and the smallest gains).
    """
    lam = np.linalg.eigvalsh(inertia)
    lmin, lmax = float(lam[0]), float(lam[-1])
    r, w = float(np.min(kR)), float(np.min(kW))
    return float(min(np.sqrt(r * lmin) / lmax, 4.0 * r * w / (w ** 2 + 4.0 * r * lmax)))


def project(theta: FloatArray, y: FloatArray, bound: float | None) -> FloatArray:
    """Goodarzi's projection of the update direction ``y`` (3,) at the estimate ``theta`` (3,)
    onto the ball of radius ``bound`` (``None``: no projection), shape (3,)."""
    if bound is None:
        return y
    n2 = float(theta @ theta)
    ty = float(theta @ y)
    if n2 < bound * bound or ty <= 0.0:
        return y
    return y - theta * (ty / n2)


class GeometricIntegralController(GeometricController):
    """Lee's controller plus Goodarzi's integral (adaptive, ``W = I``) terms.

    Parameters
    ----------
    quad_params : mapping
        The RotorPy vehicle the controller believes.
    gains : GeometricGains, optional
        Baseline gains (default: the benchmark's, :meth:`GeometricGains.benchmark`).
    gamma_x : float, optional
        Position integral gain, N/m per (m/s) (default: the benchmark's 1.0, scaled by
        ``m / 0.826``).
    gamma_R : float, optional
        Attitude integral gain (default: the benchmark's 0.1, scaled by ``J_xx / 0.0047``).
    bound_x : float or None or "default"
        ``B_theta`` of the force estimate, N (default: the benchmark's 2.0 N scaled by mass,
        24.7 % of the weight); ``None``: no projection.
    bound_R : float, optional
        A bound on the moment estimate, N m (the paper has none; default none).
    c1, c2 : float, optional
        The weights of ``e_x`` and ``e_R``, 1/s (default 0.9 times :func:`c1_bound` and
        :func:`c2_bound`, the bounds that make the paper's Lyapunov functions decrease).

    Attributes
    ----------
    theta_x : ndarray, shape (3,)
        Force estimate, N, world frame.
    theta_R : ndarray, shape (3,)
        Moment estimate, N m, body frame.
    """

    def __init__(self, quad_params: Mapping[str, Any], *, gains: GeometricGains | None = None,
                 gamma_x: float | None = None, gamma_R: float | None = None,
                 bound_x: float | str | None = "default", bound_R: float | None = None,
                 c1: float | None = None, c2: float | None = None) -> None:
        super().__init__(quad_params, gains=gains)
        m, J = self.model.mass, self.model.inertia
        self.gamma_x = 1.0 * m / BENCH_MASS if gamma_x is None else float(gamma_x)
        self.gamma_R = 0.1 * J[0, 0] / BENCH_INERTIA[0] if gamma_R is None else float(gamma_R)
        for name in ("gamma_x", "gamma_R"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"Parameter {name} must be >= 0, got {getattr(self, name)!r}")
        if isinstance(bound_x, str):
            if bound_x != "default":
                raise ValueError("Parameter bound_x must be a positive number, None or "
                                 f"'default', got {bound_x!r}")
            bound_x = 2.0 * m / BENCH_MASS
        for name, b in (("bound_x", bound_x), ("bound_R", bound_R)):
            if b is not None and not float(b) > 0:
                raise ValueError(f"Parameter {name} must be > 0 or None, got {b!r}")
        self.bound_x = None if bound_x is None else float(bound_x)
        self.bound_R = None if bound_R is None else float(bound_R)
        g = self.gains
        self.c1 = 0.9 * c1_bound(m, g.kx, g.kv) if c1 is None else float(c1)
        self.c2 = 0.9 * c2_bound(J, g.kR, g.kW) if c2 is None else float(c2)
        for name in ("c1", "c2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Parameter {name} must be > 0, got {getattr(self, name)!r}")

    def reset(self) -> None:
        """Zero the integral states and forget the time."""
        super().reset()
        self.theta_x = np.zeros(3)
        self.theta_R = np.zeros(3)

    def _force_offset(self) -> FloatArray:
        return self.theta_x

    def _moment_offset(self) -> FloatArray:
        return self.theta_R

    def _augment(self, dt: float, f: float, M: FloatArray, v: FloatArray, R: FloatArray,
                 w: FloatArray, pos: PositionCommand, eR: FloatArray, eW: FloatArray
                 ) -> tuple[float, FloatArray]:
        yx = pos.ev + self.c1 * pos.ex
        self.theta_x = self.theta_x + dt * self.gamma_x * project(self.theta_x, yx, self.bound_x)
        yR = eW + self.c2 * eR
        self.theta_R = self.theta_R + dt * self.gamma_R * project(self.theta_R, yR, self.bound_R)
        # discrete-time guard: an Euler step may leave the ball by O(dt)
        for name, bound in (("theta_x", self.bound_x), ("theta_R", self.bound_R)):
            th = getattr(self, name)
            n = float(np.linalg.norm(th))
            if bound is not None and n > bound:
                setattr(self, name, th * (bound / n))
        self.last.update(theta_x=self.theta_x.copy(), theta_R=self.theta_R.copy())
        return f, M

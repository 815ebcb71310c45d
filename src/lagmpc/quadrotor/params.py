"""Quadrotor parameters (seed paper Table 1) and the limits derived from them (eqs. 41-47).

Units follow the paper: rotor speeds in rpm, ``k_f`` in N/rpm^2, ``k_m`` in N m/rpm^2.

Frame: NED world, FRD body (z down). ``m zdd = m g - T`` at hover, ``xdd = -g theta``,
``ydd = g phi``. The paper's references ``z* = 1`` and ``z* = 0.0201 t`` are therefore below
the start point; plots label the axis "z (down)".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import FloatArray
from ..constraints import InputBounds

__all__ = ["QuadrotorParams"]


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of the quadrotor.

    Parameters
    ----------
    mass : float
        kg (Table 1: 1.587).
    gravity : float
        m/s^2 (9.81).
    arm_length : float
        ``l``, m (0.243).
    k_f : float
        Thrust constant, N/rpm^2 (4.0687e-7).
    k_m : float
        Drag-moment constant, N m/rpm^2 (8.4367e-9).
    I_xx, I_yy, I_zz : float
        Principal moments of inertia, kg m^2 (0.0213, 0.02217, 0.0282).
    max_rotor_speed : float
        ``omega_max``, rpm (4720, Sec. 4.1).
    rate_fraction : float
        Rate limits as a fraction of the input limits (0.6, eq. 47), ``0 < f``.
    paper_yaw_rate_limit : bool
        Keep the printed ``|Delta u_4| <= 0.7542`` (true, default). Eq. 47 says 60 % of the
        input limits, but 0.7542 is 60 % of the *roll* torque limit; 60 % of the yaw limit
        would be 0.1287 (false).
    motor_time_constant : float
        First-order rotor-speed lag of the nonlinear plant, s (0 = none, as in the paper).
    """

    mass: float = 1.587
    gravity: float = 9.81
    arm_length: float = 0.243
    k_f: float = 4.0687e-7
    k_m: float = 8.4367e-9
    I_xx: float = 0.0213
    I_yy: float = 0.02217
    I_zz: float = 0.0282
    max_rotor_speed: float = 4720.0
    rate_fraction: float = 0.6
    paper_yaw_rate_limit: bool = True
    motor_time_constant: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "gravity", "arm_length", "k_f", "k_m", "I_xx", "I_yy", "I_zz",
                     "max_rotor_speed", "rate_fraction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v <= 0:
                raise ValueError(f"Parameter {name} must be a positive finite number, got {v!r}")
        tm = self.motor_time_constant
        if isinstance(tm, bool) or not isinstance(tm, int | float) or not math.isfinite(tm) \
                or tm < 0:
            raise ValueError(f"Parameter motor_time_constant must be >= 0 (s), got {tm!r}")
        if not isinstance(self.paper_yaw_rate_limit, bool):
            raise TypeError("Parameter paper_yaw_rate_limit must be a bool")
        if self.max_rotor_speed <= self.hover_speed:
            raise ValueError(
                f"Parameter max_rotor_speed = {self.max_rotor_speed} rpm cannot lift the "
                f"vehicle (hover needs {self.hover_speed:.0f} rpm)")

    # ---------------------------------------------------------------- derived (eqs. 41-47)
    @property
    def weight(self) -> float:
        """``m g``, N (eq. 42: 15.568)."""
        return self.mass * self.gravity

    @property
    def hover_speed(self) -> float:
        """Rotor speed at hover, ``sqrt(m g / (4 k_f))``, rpm (Sec. 4.1: ~3093)."""
        return math.sqrt(self.weight / (4.0 * self.k_f))

    @property
    def max_thrust(self) -> float:
        """``T_max = 4 k_f omega_max^2``, N (eq. 44: 36.257)."""
        return 4.0 * self.k_f * self.max_rotor_speed**2

    @property
    def torque_limits(self) -> FloatArray:
        """``[tau_phi, tau_theta, tau_psi]`` limits, N m (eq. 45: 1.257, 1.257, 0.2145).

        The printed values equal ``l k_f (omega_max^2 - omega_h^2)`` (roll, pitch) and
        ``2 k_m (omega_max^2 - omega_h^2)`` (yaw): one rotor (pair) driven from hover to full
        speed. They are not the extremes of the eq. 5 mixer, which at hover thrust allows
        ``4 l k_f omega_h^2`` = 3.78 N m in roll.
        """
        d = self.max_rotor_speed**2 - self.hover_speed**2
        rp = self.arm_length * self.k_f * d
        return np.array([rp, rp, 2.0 * self.k_m * d])

    @property
    def u_min(self) -> FloatArray:
        """Lower input bounds ``[-m g, -tau_limits]`` (eqs. 45-46)."""
        return np.concatenate([[-self.weight], -self.torque_limits])

    @property
    def u_max(self) -> FloatArray:
        """Upper input bounds ``[T_max - m g, tau_limits]`` (eqs. 45-46: 20.689, ...)."""
        return np.concatenate([[self.max_thrust - self.weight], self.torque_limits])

    @property
    def du_max(self) -> FloatArray:
        """Upper rate bounds per sample (eq. 47: 12.413, 0.7542, 0.7542, 0.7542)."""
        d = self.rate_fraction * self.u_max
        if self.paper_yaw_rate_limit:
            d[3] = self.rate_fraction * self.torque_limits[0]
        return d

    @property
    def du_min(self) -> FloatArray:
        """Lower rate bounds per sample (eq. 47: -9.3408, -0.7542, -0.7542, -0.7542)."""
        d = self.rate_fraction * self.u_min
        if self.paper_yaw_rate_limit:
            d[3] = -self.rate_fraction * self.torque_limits[0]
        return d

    def input_bounds(self) -> InputBounds:
        """Hard bounds on ``u = [T - m g, tau_phi, tau_theta, tau_psi]`` and ``Delta u``."""
        return InputBounds(u_min=self.u_min, u_max=self.u_max, du_min=self.du_min,
                           du_max=self.du_max)

    @property
    def inertia(self) -> FloatArray:
        """Diagonal of the inertia matrix, kg m^2, shape (3,)."""
        return np.array([self.I_xx, self.I_yy, self.I_zz])

    def mixer(self) -> FloatArray:
        """Eq. 5: ``[T, tau_phi, tau_theta, tau_psi] = mixer @ omega^2`` (omega in rpm)."""
        lk = self.arm_length * self.k_f
        km = self.k_m
        return np.array([
            [self.k_f, self.k_f, self.k_f, self.k_f],
            [-lk, lk, lk, -lk],
            [lk, lk, -lk, -lk],
            [km, -km, km, -km],
        ])

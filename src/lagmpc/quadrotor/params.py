"""Physical parameters of the quadrotor (seed paper Table 1) and quantities derived from them.

The controller's input limits (eqs. 45-47), which are a design choice, are in
:mod:`lagmpc.quadrotor.limits`.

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
    motor_time_constant: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "gravity", "arm_length", "k_f", "k_m", "I_xx", "I_yy", "I_zz",
                     "max_rotor_speed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v <= 0:
                raise ValueError(f"Parameter {name} must be a positive finite number, got {v!r}")
        tm = self.motor_time_constant
        if isinstance(tm, bool) or not isinstance(tm, int | float) or not math.isfinite(tm) \
                or tm < 0:
            raise ValueError(f"Parameter motor_time_constant must be >= 0 (s), got {tm!r}")
        if self.max_rotor_speed <= self.hover_speed:
            raise ValueError(
                f"Parameter max_rotor_speed = {self.max_rotor_speed} rpm cannot lift the "
                f"vehicle (hover needs {self.hover_speed:.0f} rpm)")

    # ---------------------------------------------------------------- derived (eqs. 41-44)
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

"""The nonlinear quadrotor: Newton-Euler rigid body with its frame's mixer and rotor limits.

Integration state ``s = [xi (3), v (3), zeta (3), omega (3), w (4)]``: world position and
velocity (NED, m, m/s), ZYX Euler angles ``[phi, theta, psi]`` (rad), body rates
``[p, q, r]`` (FRD, rad/s) and rotor speeds (rpm). Equations:

* ``xi' = v``, ``m v' = [0, 0, m g] + R(zeta) [0, 0, -T]``  (eq. 10, R of eq. 2)
* ``omega = J(zeta) zeta'``  (eq. 3; J maps Euler rates to body rates), so
  ``zeta' = J^-1 omega``
* ``I omega' = tau - omega x (I omega)``  (Euler's equations; the paper's eq. 6 writes them in
  Euler rates, which is only right at small angles)
* ``[T, tau] = mixer @ w^2`` (eq. 5 for ``frame="paper"``, else
  :meth:`~lagmpc.quadrotor.params.QuadrotorParams.mixer` of the frame), each rotor speed
  saturated to ``[0, omega_max]``; with a motor time constant ``tau_m > 0``,
  ``tau_m w' = w_cmd - w``.

A fixed-step RK4 integrates ``substeps`` steps per control period under a zero-order-hold
input. The controller sees the paper's state ``X`` (eq. 12) with Euler-angle rates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._compile import njit
from .._validation import FloatArray, as_float_array, as_int
from .params import QuadrotorParams

__all__ = ["QuadrotorPlant", "state_derivative"]


@njit
def _deriv(s: np.ndarray, w_cmd: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    m, g, lk, kf, km = p[0], p[1], p[2], p[3], p[4]
    Ixx, Iyy, Izz, tau_m = p[5], p[6], p[7], p[8]
    if tau_m > 0.0:
        w1, w2, w3, w4 = s[12], s[13], s[14], s[15]
    else:
        w1, w2, w3, w4 = w_cmd[0], w_cmd[1], w_cmd[2], w_cmd[3]
    q1, q2, q3, q4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    if p[19] == 0.0:  # the paper's eq. 5, written out (frame "paper")
        T = kf * (q1 + q2 + q3 + q4)
        tx = lk * (q2 + q3 - q1 - q4)
        ty = lk * (q1 + q2 - q3 - q4)
        tz = km * (q1 + q3 - q2 - q4)
    else:  # any other frame: the mixer matrix, row-major in p[20:36]
        T = p[20] * q1 + p[21] * q2 + p[22] * q3 + p[23] * q4
        tx = p[24] * q1 + p[25] * q2 + p[26] * q3 + p[27] * q4
        ty = p[28] * q1 + p[29] * q2 + p[30] * q3 + p[31] * q4
        tz = p[32] * q1 + p[33] * q2 + p[34] * q3 + p[35] * q4
    phi, th, psi = s[6], s[7], s[8]
    P, Q, Rr = s[9], s[10], s[11]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(psi), math.sin(psi)
    # third column of R (eq. 2)
    r13 = cp * st * cf + sp * sf
    r23 = sp * st * cf - cp * sf
    r33 = ct * cf
    out[0] = s[3]
    out[1] = s[4]
    out[2] = s[5]
    out[3] = -T / m * r13 + p[9] / m
    out[4] = -T / m * r23 + p[10] / m
    out[5] = g - T / m * r33 + p[11] / m
    # Euler-angle rates from body rates (inverse of eq. 3)
    tmp = Q * sf + Rr * cf
    out[6] = P + tmp * st / ct
    out[7] = Q * cf - Rr * sf
    out[8] = tmp / ct
    out[9] = (tx + p[12] - (Izz - Iyy) * Q * Rr) / Ixx
    out[10] = (ty + p[13] - (Ixx - Izz) * P * Rr) / Iyy
    out[11] = (tz + p[14] - (Iyy - Ixx) * P * Q) / Izz
    if tau_m > 0.0:
        out[12] = (w_cmd[0] - w1) / tau_m
        out[13] = (w_cmd[1] - w2) / tau_m
        out[14] = (w_cmd[2] - w3) / tau_m
        out[15] = (w_cmd[3] - w4) / tau_m
    else:
        out[12] = 0.0
        out[13] = 0.0
        out[14] = 0.0
        out[15] = 0.0


@njit
def _rk4(s: np.ndarray, w_cmd: np.ndarray, p: np.ndarray, h: float, n: int) -> None:
    k1 = np.empty(16)
    k2 = np.empty(16)
    k3 = np.empty(16)
    k4 = np.empty(16)
    tmp = np.empty(16)
    for _ in range(n):
        _deriv(s, w_cmd, p, k1)
        for i in range(16):
            tmp[i] = s[i] + 0.5 * h * k1[i]
        _deriv(tmp, w_cmd, p, k2)
        for i in range(16):
            tmp[i] = s[i] + 0.5 * h * k2[i]
        _deriv(tmp, w_cmd, p, k3)
        for i in range(16):
            tmp[i] = s[i] + h * k3[i]
        _deriv(tmp, w_cmd, p, k4)
        for i in range(16):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def _packed(params: QuadrotorParams, force: FloatArray | None = None,
            torque: FloatArray | None = None) -> FloatArray:
    f = np.zeros(3) if force is None else force
    t = np.zeros(3) if torque is None else torque
    # p[15:19] reserved (zeros) for the drag coefficient and wind of the realistic-flight
    # plant; p[19] selects the written-out eq. 5 (0) or the frame's mixer in p[20:36] (1).
    generic = 0.0 if params.frame == "paper" else 1.0
    return np.array([params.mass, params.gravity, params.arm_length * params.k_f, params.k_f,
                     params.k_m, params.I_xx, params.I_yy, params.I_zz,
                     params.motor_time_constant, *f, *t, 0.0, 0.0, 0.0, 0.0, generic,
                     *params.mixer().ravel()])


def _euler_rate_matrix(phi: float, theta: float) -> FloatArray:
    """J of eq. 3: body rates = J @ Euler-angle rates."""
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def state_derivative(params: QuadrotorParams, X: FloatArray, u: FloatArray) -> FloatArray:
    """``dX/dt`` of the nonlinear model in the paper's coordinates (no rotor saturation).

    Parameters
    ----------
    params : QuadrotorParams
    X : ndarray, shape (12,)
        ``[x, y, z, xd, yd, zd, phi, theta, psi, phid, thetad, psid]``.
    u : ndarray, shape (4,)
        ``[T - m g, tau_phi, tau_theta, tau_psi]`` (N, N m).

    Returns
    -------
    ndarray, shape (12,)
    """
    X = as_float_array("X", X, shape=(12,))
    u = as_float_array("u", u, shape=(4,))
    phi, th = X[6], X[7]
    J = _euler_rate_matrix(phi, th)
    zd = X[9:12]
    omega = J @ zd
    T = u[0] + params.weight
    tau = u[1:]
    s = np.zeros(16)
    s[:9] = X[:9]
    s[9:12] = omega
    out = np.zeros(16)
    # Drive _deriv with rotor speeds that realise (T, tau) exactly (no clipping).
    w2 = np.linalg.solve(params.mixer(), np.concatenate([[T], tau]))
    w = np.sqrt(np.maximum(w2, 0.0)) if (w2 >= 0).all() else None
    p = _packed(params)
    p[8] = 0.0
    if w is None:  # negative w^2 can't be realised by rotors; evaluate the forces directly
        raise ValueError("Parameter u needs a negative squared rotor speed")
    _deriv(s, w, p, out)
    # zeta'' = J^-1 (omega' - J' zeta')
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
    dJ_dphi = np.array([[0.0, 0.0, 0.0], [0.0, -sf, cf * ct], [0.0, -cf, -sf * ct]])
    dJ_dth = np.array([[0.0, 0.0, -ct], [0.0, 0.0, -sf * st], [0.0, 0.0, -cf * st]])
    Jdot = dJ_dphi * zd[0] + dJ_dth * zd[1]
    zdd = np.linalg.solve(J, out[9:12] - Jdot @ zd)
    return np.concatenate([out[:6], zd, zdd])


class QuadrotorPlant:
    """The nonlinear quadrotor as a sampled plant: ``step(u)`` advances one control period.

    Parameters
    ----------
    params : QuadrotorParams
    dt : float
        Control period, s.
    substeps : int
        RK4 steps per control period (default 10).
    x0 : array_like, shape (12,), optional
        Initial paper state (default hover at the origin).
    external_force : array_like, shape (3,)
        Constant disturbance force in the world (NED) frame, N (e.g. a steady wind).
    external_torque : array_like, shape (3,)
        Constant disturbance torque in the body (FRD) frame, N m.

    Attributes
    ----------
    saturated_steps : int
        Control periods in which at least one rotor command was clipped to ``[0, omega_max]``.
    last_applied : ndarray, shape (4,)
        The input actually produced by the rotors in the last period (after saturation).
    """

    n_states = 12
    n_inputs = 4

    def __init__(self, params: QuadrotorParams, dt: float, *, substeps: int = 10,
                 x0: FloatArray | None = None, external_force: Any = (0.0, 0.0, 0.0),
                 external_torque: Any = (0.0, 0.0, 0.0)) -> None:
        if not isinstance(params, QuadrotorParams):
            raise TypeError(
                f"Parameter params must be QuadrotorParams, got {type(params).__name__}")
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"Parameter dt must be a positive float (s), got {dt!r}")
        self.params = params
        self.dt = dt
        self.substeps = as_int("substeps", substeps, minimum=1)
        self.external_force = as_float_array("external_force", external_force, shape=(3,))
        self.external_torque = as_float_array("external_torque", external_torque, shape=(3,))
        self._p = _packed(params, self.external_force, self.external_torque)
        self._mix_inv = np.linalg.inv(params.mixer())
        self._mix = params.mixer()
        self._w2_max = params.max_rotor_speed**2
        self.reset(x0)

    def reset(self, x0: FloatArray | None = None) -> None:
        """Return to ``x0`` (default hover at the origin) with rotors at hover speed."""
        X = np.zeros(12) if x0 is None else as_float_array("x0", x0, shape=(12,))
        s = np.zeros(16)
        s[:9] = X[:9]
        s[9:12] = _euler_rate_matrix(X[6], X[7]) @ X[9:12]
        s[12:16] = self.params.hover_speed
        self._s = s
        self.saturated_steps = 0
        self.last_applied = np.zeros(4)

    @property
    def state(self) -> FloatArray:
        """The paper's state ``X`` (eq. 12), shape (12,)."""
        s = self._s
        X = np.empty(12)
        X[:9] = s[:9]
        X[9:12] = np.linalg.solve(_euler_rate_matrix(s[6], s[7]), s[9:12])
        return X

    @property
    def rotor_speeds(self) -> FloatArray:
        """Current rotor speeds, rpm, shape (4,) (the commanded ones when there is no lag)."""
        return self._s[12:16].copy()

    def step(self, u: FloatArray) -> FloatArray:
        """Apply ``u = [T - m g, tau_phi, tau_theta, tau_psi]`` for one period; return ``X``."""
        u = np.asarray(u, dtype=float)
        if u.shape != (4,):
            raise ValueError(f"Parameter u has shape {u.shape} but should be (4,)")
        if not np.isfinite(u).all():
            raise ValueError(f"Parameter u must be finite, got {u}")
        wrench = u.copy()
        wrench[0] += self.params.weight
        w2 = self._mix_inv @ wrench
        w2c = np.minimum(np.maximum(w2, 0.0), self._w2_max)
        if np.any(w2c != w2):
            self.saturated_steps += 1
        w_cmd = np.sqrt(w2c)
        if self.params.motor_time_constant == 0.0:
            self._s[12:16] = w_cmd
        applied = self._mix @ w2c
        applied[0] -= self.params.weight
        self.last_applied = applied
        _rk4(self._s, w_cmd, self._p, self.dt / self.substeps, self.substeps)
        return self.state

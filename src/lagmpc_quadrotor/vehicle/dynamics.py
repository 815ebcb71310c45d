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
  :meth:`~lagmpc_quadrotor.vehicle.params.QuadrotorParams.mixer` of the frame), each rotor speed
  saturated to ``[0, omega_max]``; with a motor time constant ``tau_m > 0``,
  ``tau_m w' = w_cmd - w``.

Over each of ``substeps`` substeps per control period (zero-order-hold command) the rotor
speeds take their exact first-order solution, so any ``tau_m >= 0`` integrates stably, and the
rigid body takes one classical RK4 step driven by that rotor solution. Optional linear
aerodynamic drag ``-c_d (v - v_wind)`` (world frame) couples the body to a wind velocity
that is held over each control period. The controller sees the paper's state ``X``
(eq. 12) with Euler-angle rates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lagmpc.jit import njit, njit_inner
from lagmpc.validation import FloatArray, as_float_array, as_int

from .params import QuadrotorParams

__all__ = ["QuadrotorPlant", "state_derivative"]


@njit_inner
def _body_deriv(s: np.ndarray, w1: float, w2: float, w3: float, w4: float, p: np.ndarray,
                out: np.ndarray) -> None:
    """Rigid-body part (``out[0:12]``) of ``ds/dt`` for given rotor speeds (rpm)."""
    m, g, lk, kf, km = p[0], p[1], p[2], p[3], p[4]
    Ixx, Iyy, Izz = p[5], p[6], p[7]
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
    # linear aerodynamic drag on the air-relative velocity (world frame): -c (v - v_wind)
    cd = p[15]
    out[0] = s[3]
    out[1] = s[4]
    out[2] = s[5]
    out[3] = -T / m * r13 + (p[9] - cd * (s[3] - p[16])) / m
    out[4] = -T / m * r23 + (p[10] - cd * (s[4] - p[17])) / m
    out[5] = g - T / m * r33 + (p[11] - cd * (s[5] - p[18])) / m
    # Euler-angle rates from body rates (inverse of eq. 3)
    tmp = Q * sf + Rr * cf
    out[6] = P + tmp * st / ct
    out[7] = Q * cf - Rr * sf
    out[8] = tmp / ct
    out[9] = (tx + p[12] - (Izz - Iyy) * Q * Rr) / Ixx
    out[10] = (ty + p[13] - (Ixx - Izz) * P * Rr) / Iyy
    out[11] = (tz + p[14] - (Iyy - Ixx) * P * Q) / Izz


@njit
def _deriv(s: np.ndarray, w_cmd: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Full ``ds/dt`` (rigid body and ``tau_m w' = w_cmd - w``); used by state_derivative."""
    tau_m = p[8]
    if tau_m > 0.0:
        _body_deriv(s, s[12], s[13], s[14], s[15], p, out)
        for i in range(4):
            out[12 + i] = (w_cmd[i] - s[12 + i]) / tau_m
    else:
        _body_deriv(s, w_cmd[0], w_cmd[1], w_cmd[2], w_cmd[3], p, out)
        for i in range(4):
            out[12 + i] = 0.0


@njit_inner
def _rotor_at(w0: np.ndarray, w_cmd: np.ndarray, tau_m: float, t: float, out: np.ndarray
              ) -> None:
    """Exact rotor speeds ``w_cmd + (w0 - w_cmd) exp(-t / tau_m)`` (``w_cmd`` if tau_m = 0)."""
    if tau_m > 0.0:
        e = math.exp(-t / tau_m)
        for i in range(4):
            out[i] = w_cmd[i] + (w0[i] - w_cmd[i]) * e
    else:
        for i in range(4):
            out[i] = w_cmd[i]


@njit
def _rk4(s: np.ndarray, w_cmd: np.ndarray, p: np.ndarray, h: float, n: int) -> None:
    """``n`` substeps of length ``h``: exact first-order rotor update, RK4 rigid body.

    Over a substep the rotor speeds follow their exact solution
    ``w(t) = w_cmd + (w0 - w_cmd) exp(-t/tau_m)`` (stable for every ``tau_m >= 0``); the
    rigid body is integrated by classical RK4 with the rotor speeds evaluated on that
    solution at ``t``, ``t + h/2`` and ``t + h`` (a time-varying input, so RK4 keeps its
    fourth order in ``h`` for the body). When ``tau_m < h`` the rotor transient is shorter
    than a substep and RK4's Simpson-like quadrature of it would be coarse, so the substep is
    split into ``min(ceil(h / tau_m), 64)`` equal body steps (the split stops at 64: below
    ``h/64`` the unresolved transient's area, ~``tau_m (w0 - w_cmd)``, vanishes with
    ``tau_m``).
    """
    tau_m = p[8]
    if tau_m > 0.0 and tau_m < h:
        split = min(int(math.ceil(h / tau_m)), 64)  # noqa: RUF046 (numba)
        h = h / split
        n = n * split
    k1 = np.empty(16)
    k2 = np.empty(16)
    k3 = np.empty(16)
    k4 = np.empty(16)
    tmp = np.empty(16)
    w0 = np.empty(4)
    wm = np.empty(4)
    w1 = np.empty(4)
    for _ in range(n):
        for i in range(4):
            w0[i] = s[12 + i] if tau_m > 0.0 else w_cmd[i]
        _rotor_at(w0, w_cmd, tau_m, 0.5 * h, wm)
        _rotor_at(w0, w_cmd, tau_m, h, w1)
        _body_deriv(s, w0[0], w0[1], w0[2], w0[3], p, k1)
        for i in range(12):
            tmp[i] = s[i] + 0.5 * h * k1[i]
        _body_deriv(tmp, wm[0], wm[1], wm[2], wm[3], p, k2)
        for i in range(12):
            tmp[i] = s[i] + 0.5 * h * k2[i]
        _body_deriv(tmp, wm[0], wm[1], wm[2], wm[3], p, k3)
        for i in range(12):
            tmp[i] = s[i] + h * k3[i]
        _body_deriv(tmp, w1[0], w1[1], w1[2], w1[3], p, k4)
        for i in range(12):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(4):
            s[12 + i] = w1[i]


def _packed(params: QuadrotorParams, force: FloatArray | None = None,
            torque: FloatArray | None = None, drag: float = 0.0,
            wind: FloatArray | None = None) -> FloatArray:
    f = np.zeros(3) if force is None else force
    t = np.zeros(3) if torque is None else torque
    w = np.zeros(3) if wind is None else wind
    # p[15] drag coefficient, p[16:19] wind velocity (updated per period by the plant);
    # p[19] selects the written-out eq. 5 (0) or the frame's mixer in p[20:36] (1).
    generic = 0.0 if params.frame == "paper" else 1.0
    return np.array([params.mass, params.gravity, params.arm_length * params.k_f, params.k_f,
                     params.k_m, params.I_xx, params.I_yy, params.I_zz,
                     params.motor_time_constant, *f, *t, float(drag), *w, generic,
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
    drag_coefficient : float
        Linear translational drag ``c_d``, N s/m (default 0): force ``-c_d (v - v_wind)``.
    hover_thrust : float, optional
        The thrust the controller's input is a deviation from, N: the rotors are asked for
        ``T = u_1 + hover_thrust``. Default: this vehicle's weight. Give the *design* model's
        ``m g`` to model a mass mismatch (the controller does not know the true weight).
    wind : callable, optional
        ``wind(t) -> (3,)`` wind velocity in the world (NED) frame, m/s, evaluated at the
        start of each control period and held over it (e.g. a constant wind plus Dryden
        gusts, :class:`lagmpc_quadrotor.vehicle.wind.WindField`). Default: still air.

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
                 external_torque: Any = (0.0, 0.0, 0.0), drag_coefficient: float = 0.0,
                 wind: Any = None, hover_thrust: float | None = None) -> None:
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
        cd = float(drag_coefficient)
        if not math.isfinite(cd) or cd < 0:
            raise ValueError(
                f"Parameter drag_coefficient must be a finite number >= 0 (N s/m), got {cd!r}")
        if wind is not None and not callable(wind):
            raise TypeError("Parameter wind must be a callable wind(t) -> (3,) or None")
        self.drag_coefficient = cd
        ht = params.weight if hover_thrust is None else float(hover_thrust)
        if not math.isfinite(ht) or ht <= 0:
            raise ValueError(f"Parameter hover_thrust must be a positive number (N), got {ht!r}")
        self.hover_thrust = ht
        self.wind = wind
        self._p = _packed(params, self.external_force, self.external_torque, cd)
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
        self.t = 0.0
        if getattr(self, "wind", None) is not None and hasattr(self.wind, "reset"):
            self.wind.reset()
        self.saturated_steps = 0
        self.last_applied = np.zeros(4)

    @property
    def state(self) -> FloatArray:
        """The paper's state ``X`` (eq. 12), shape (12,)."""
        s = self._s
        X = np.empty(12)
        X[:9] = s[:9]
        phi, th = s[6], s[7]
        if not (math.isfinite(phi) and math.isfinite(th)):  # the caller reports non-finite
            X[9:12] = np.nan
            return X
        # Euler-angle rates from body rates: the closed-form inverse of eq. 3's J
        sf, cf, ct, tt = math.sin(phi), math.cos(phi), math.cos(th), math.tan(th)
        p, q, r = s[9], s[10], s[11]
        X[9] = p + (q * sf + r * cf) * tt
        X[10] = q * cf - r * sf
        X[11] = (q * sf + r * cf) / ct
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
        wrench[0] += self.hover_thrust
        w2 = self._mix_inv @ wrench
        w2c = np.minimum(np.maximum(w2, 0.0), self._w2_max)
        if np.any(w2c != w2):
            self.saturated_steps += 1
        w_cmd = np.sqrt(w2c)
        if self.params.motor_time_constant == 0.0:
            self._s[12:16] = w_cmd
        applied = self._mix @ w2c
        applied[0] -= self.hover_thrust
        self.last_applied = applied
        if self.wind is not None:
            v_w = np.asarray(self.wind(self.t), dtype=float)
            if v_w.shape != (3,) or not np.isfinite(v_w).all():
                raise ValueError(f"Parameter wind returned {v_w!r}; expected 3 finite numbers")
            self._p[16:19] = v_w
        _rk4(self._s, w_cmd, self._p, self.dt / self.substeps, self.substeps)
        self.t += self.dt
        return self.state

    @property
    def wind_velocity(self) -> FloatArray:
        """The wind velocity held over the last period, world NED, m/s, shape (3,) (zeros in
        still air)."""
        return self._p[16:19].copy()

    @property
    def actuator_wrench(self) -> FloatArray:
        """``[T - m g, tau_phi, tau_theta, tau_psi]`` the rotors produce now (N, N m), shape (4,).

        With a motor lag this lags the command; it is the plant's true value of the lag states
        of an actuator-aware design model (:func:`lagmpc.actuators.with_actuators`).
        """
        w = self._s[12:16]
        out = self._mix @ (w * w)
        out[0] -= self.hover_thrust
        return out

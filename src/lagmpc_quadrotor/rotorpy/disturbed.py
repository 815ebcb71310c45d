"""RotorPy's Multirotor with the disturbances of a stress protocol (needs ``[rotorpy]``).

:class:`DisturbedMultirotor` is ``rotorpy.vehicles.multirotor.Multirotor`` with

* an external force (world frame, N) and moment (body frame, N m), held over each step;
* a thrust-and-drag-torque efficiency per rotor (a damaged or worn rotor: its ``k_eta`` and
  ``k_m`` times the efficiency, in the plant only);
* motor noise from its own seeded generator: ``N(0, motor_noise_std)`` rad/s added to the
  rotor-speed *state* after every step, then clipped to the speed limits (as RotorPy's own
  ``motor_noise_std`` does with NumPy's global generator, which a per-trial seed cannot
  reproduce in a worker process).

Everything else is RotorPy's: its ``step`` (``scipy.integrate.solve_ivp`` with the vehicle's
``integrator_kwargs``, quaternion renormalisation) and its model. The derivative is RotorPy's
``_s_dot_fn`` rewritten as one compiled kernel (numba when installed) with the same
equations - rigid body, first-order motors, parasitic drag, rotor drag (H force), induced
inflow, translational lift and flapping moments - plus the disturbances; the tests compare it
with RotorPy's own to 1e-12 at random states. RotorPy's takes ~75 us per call and the
integrator calls it ~20 times per 10 ms step, which made the plant most of a trial's cost.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from rotorpy.vehicles.multirotor import Multirotor

from lagmpc.jit import njit
from lagmpc.validation import FloatArray, as_float_array

__all__ = ["DisturbedMultirotor", "rotorpy_derivative"]


@njit
def _derivative(s: FloatArray, cmd: FloatArray, mass: float, J: FloatArray, Jinv: FloatArray,
                geom: FloatArray, k_eta: FloatArray, k_m: FloatArray, dirs: FloatArray,
                tau_m: float, aero: bool, c_D: FloatArray, k_d: float, k_z: float, k_h: float,
                k_flap: float, force_w: FloatArray, torque_b: FloatArray, gravity: float
                ) -> FloatArray:  # pragma: no cover - compiled
    out = np.zeros(20)
    q0, q1, q2, q3 = s[6], s[7], s[8], s[9]
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    x, y, z, w = q0 / n, q1 / n, q2 / n, q3 / n
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    om = s[10:13]
    rs = s[16:20]
    # airspeed in the body frame
    dv = s[3:6] - s[13:16]
    va = np.empty(3)
    for i in range(3):
        va[i] = R[0, i] * dv[0] + R[1, i] * dv[1] + R[2, i] * dv[2]
    F = np.zeros(3)
    M = np.zeros(3)
    for i in range(4):
        r = geom[i]
        lx = va[0] + om[1] * r[2] - om[2] * r[1]
        ly = va[1] + om[2] * r[0] - om[0] * r[2]
        lz = va[2] + om[0] * r[1] - om[1] * r[0]
        wi = rs[i]
        fx, fy, fz = 0.0, 0.0, k_eta[i] * wi * wi
        if aero:
            fz += k_h * (lx * lx + ly * ly)
            fx += -wi * k_d * lx
            fy += -wi * k_d * ly
            fz += -wi * k_z * lz
            # flapping moment -k_flap w_i (l x e3) = -k_flap w_i (ly, -lx, 0)
            M[0] += -k_flap * wi * ly
            M[1] += k_flap * wi * lx
        F[0] += fx
        F[1] += fy
        F[2] += fz
        M[0] += r[1] * fz - r[2] * fy
        M[1] += r[2] * fx - r[0] * fz
        M[2] += r[0] * fy - r[1] * fx + dirs[i] * k_m[i] * wi * wi
    if aero:
        sp = math.sqrt(va[0] * va[0] + va[1] * va[1] + va[2] * va[2])
        for i in range(3):
            F[i] += -sp * c_D[i] * va[i]
    for i in range(3):
        out[i] = s[3 + i]
        out[3 + i] = (R[i, 0] * F[0] + R[i, 1] * F[1] + R[i, 2] * F[2] + force_w[i]) / mass
    out[5] -= gravity
    # quaternion rate 0.5 G^T w (RotorPy's quat_dot, on the unnormalised q)
    out[6] = 0.5 * (q3 * om[0] - q2 * om[1] + q1 * om[2])
    out[7] = 0.5 * (q2 * om[0] + q3 * om[1] - q0 * om[2])
    out[8] = 0.5 * (-q1 * om[0] + q0 * om[1] + q3 * om[2])
    out[9] = 0.5 * (-q0 * om[0] - q1 * om[1] - q2 * om[2])
    Jw = J @ om
    tau = np.empty(3)
    tau[0] = M[0] + torque_b[0] - (om[1] * Jw[2] - om[2] * Jw[1])
    tau[1] = M[1] + torque_b[1] - (om[2] * Jw[0] - om[0] * Jw[2])
    tau[2] = M[2] + torque_b[2] - (om[0] * Jw[1] - om[1] * Jw[0])
    out[10:13] = Jinv @ tau
    for i in range(4):
        out[16 + i] = (cmd[i] - rs[i]) / tau_m
    return out


def rotorpy_derivative(vehicle: Multirotor, s: Any, cmd_rotor_speeds: Any, *,
                       force: Any = (0.0, 0.0, 0.0), torque: Any = (0.0, 0.0, 0.0),
                       efficiency: Any = (1.0, 1.0, 1.0, 1.0)) -> FloatArray:
    """The state derivative of RotorPy's ``vehicle`` (its ``_s_dot_fn``), with disturbances.

    Parameters
    ----------
    vehicle : rotorpy.vehicles.multirotor.Multirotor
        Its mass, inertia, rotor geometry, coefficients, motor lag and aerodynamics.
    s : array_like, shape (20,)
        RotorPy's state vector ``[x, v, q, w, wind, rotor_speeds]``.
    cmd_rotor_speeds : array_like, shape (4,)
        rad/s (already clipped to the limits, as RotorPy's ``step`` does).
    force : array_like, shape (3,)
        External force, world frame, N.
    torque : array_like, shape (3,)
        External moment, body frame, N m.
    efficiency : array_like, shape (4,)
        Each rotor's thrust and drag-torque factor.

    Returns
    -------
    ndarray, shape (20,)
    """
    eff = np.asarray(efficiency, dtype=float)
    return _derivative(np.asarray(s, dtype=float), np.asarray(cmd_rotor_speeds, dtype=float),
                       float(vehicle.mass), vehicle.inertia, vehicle.inv_inertia,
                       np.ascontiguousarray(vehicle.rotor_geometry, dtype=float),
                       vehicle.k_eta * eff, vehicle.k_m * eff,
                       np.asarray(vehicle.rotor_dir, dtype=float), float(vehicle.tau_m),
                       bool(vehicle.aero), np.diag(vehicle.drag_matrix).copy(),
                       float(vehicle.k_d), float(vehicle.k_z), float(vehicle.k_h),
                       float(vehicle.k_flap), np.asarray(force, dtype=float),
                       np.asarray(torque, dtype=float), float(vehicle.g))


class DisturbedMultirotor(Multirotor):
    """RotorPy's Multirotor with an external wrench, rotor efficiencies and seeded motor noise.

    Parameters
    ----------
    quad_params : mapping
        RotorPy's vehicle dict (its ``motor_noise_std`` is ignored: see ``motor_noise_std``).
    initial_state : mapping
        RotorPy's state dict (``x, v, q, w, wind, rotor_speeds``).
    control_abstraction : str
        As RotorPy's (default ``'cmd_motor_speeds'``).
    aero : bool
        RotorPy's aerodynamics (drag, rotor drag) on or off.
    integrator_kwargs : mapping, optional
        ``solve_ivp`` options (default RotorPy's, ``{'method': 'RK45'}``).
    efficiency : array_like, shape (4,), optional
        Thrust and drag-torque factor of each rotor (default 1), ``> 0``; fixed for the
        vehicle's life.
    motor_noise_std : float
        Standard deviation of the noise added to each rotor speed after every step, rad/s.
    rng : numpy.random.Generator, optional
        Its source (required with ``motor_noise_std > 0``).

    Attributes
    ----------
    external_force : ndarray, shape (3,)
        World-frame force, N, applied over the next step (set it before each step).
    external_torque : ndarray, shape (3,)
        Body-frame moment, N m, likewise.
    """

    def __init__(self, quad_params: Mapping[str, Any], *, initial_state: Mapping[str, Any],
                 control_abstraction: str = "cmd_motor_speeds", aero: bool = True,
                 integrator_kwargs: Mapping[str, Any] | None = None, efficiency: Any = None,
                 motor_noise_std: float = 0.0, rng: np.random.Generator | None = None) -> None:
        params = dict(quad_params)
        params["motor_noise_std"] = 0.0
        super().__init__(params, initial_state=dict(initial_state),
                         control_abstraction=control_abstraction, aero=aero,
                         integrator_kwargs=None if integrator_kwargs is None
                         else dict(integrator_kwargs))
        if int(self.num_rotors) != 4:
            raise ValueError(f"Parameter quad_params must have 4 rotors, got {self.num_rotors}")
        eff = np.ones(4) if efficiency is None else as_float_array(
            "efficiency", efficiency, shape=(4,))
        if np.any(eff <= 0):
            raise ValueError(f"Parameter efficiency must be > 0 per rotor, got {eff.tolist()}")
        self.efficiency = eff
        sd = float(motor_noise_std)
        if not (math.isfinite(sd) and sd >= 0):
            raise ValueError(f"Parameter motor_noise_std must be >= 0 (rad/s), got "
                             f"{motor_noise_std!r}")
        if sd > 0 and not isinstance(rng, np.random.Generator):
            raise TypeError("Parameter rng must be a numpy Generator when motor_noise_std > 0")
        self.motor_noise_std = sd
        self.rng = rng
        self.external_force = np.zeros(3)
        self.external_torque = np.zeros(3)
        self._geom = np.ascontiguousarray(self.rotor_geometry, dtype=float)
        self._c_D = np.diag(self.drag_matrix).astype(float)
        self._dirs = np.asarray(self.rotor_dir, dtype=float)
        self._k_eta = self.k_eta * eff
        self._k_m = self.k_m * eff

    def _s_dot_fn(self, t: float, s: FloatArray, cmd_rotor_speeds: FloatArray) -> FloatArray:
        """RotorPy's state derivative with the disturbances (see the module docstring)."""
        return _derivative(s, np.asarray(cmd_rotor_speeds, dtype=float), float(self.mass),
                           self.inertia, self.inv_inertia, self._geom,
                           self._k_eta, self._k_m,
                           self._dirs, float(self.tau_m), bool(self.aero), self._c_D,
                           float(self.k_d), float(self.k_z), float(self.k_h),
                           float(self.k_flap), self.external_force, self.external_torque,
                           float(self.g))

    def step(self, state: Mapping[str, Any], control: Mapping[str, Any], t_step: float
             ) -> dict[str, Any]:
        """RotorPy's step, then the seeded motor noise on the rotor speeds."""
        out: dict[str, Any] = super().step(state, control, t_step)
        if self.motor_noise_std > 0 and self.rng is not None:
            rs = out["rotor_speeds"] + self.rng.normal(0.0, self.motor_noise_std, 4)
            out["rotor_speeds"] = np.clip(rs, self.rotor_speed_min, self.rotor_speed_max)
        return out

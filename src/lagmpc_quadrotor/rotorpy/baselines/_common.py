"""What every baseline shares: the vehicle model it believes, reading RotorPy's state and
flat-output dicts, the command dict RotorPy's ``SE3Control`` returns."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ._so3 import E3, cross, quat_to_rot, rot_to_quat

__all__ = ["GRAVITY", "VehicleModel", "command_dict", "read_flat", "read_state"]

GRAVITY = 9.81
"""m/s^2, the value RotorPy's Multirotor uses."""

_REQUIRED = ("mass", "Ixx", "Iyy", "Izz", "num_rotors", "rotor_pos", "rotor_directions",
             "k_eta", "k_m", "rotor_speed_min", "rotor_speed_max")


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """The rigid-body and rotor model a controller believes, from a RotorPy ``quad_params``.

    Build it with :meth:`from_quad_params`. Rotor ``i`` sits at ``rotor_pos[i]`` (FLU body,
    m), pushes ``k_eta w_i^2`` along body z and reacts with ``direction_i k_m w_i^2`` about
    it, as in RotorPy's Multirotor.

    Attributes
    ----------
    mass : float
        kg.
    inertia : ndarray, shape (3, 3)
        kg m^2.
    inv_inertia : ndarray, shape (3, 3)
    k_eta : float
        Thrust coefficient, N/(rad/s)^2.
    k_m : float
        Yaw-moment coefficient, N m/(rad/s)^2.
    rotor_speed_min, rotor_speed_max : float
        rad/s.
    rotor_pos : ndarray, shape (4, 3)
        m, FLU body frame.
    f_to_TM : ndarray, shape (4, 4)
        Rotor thrusts (N) -> ``[thrust (N), moment (N m, body)]``.
    TM_to_f : ndarray, shape (4, 4)
        Its inverse (the mixer).
    g : float
        m/s^2.
    """

    mass: float
    inertia: FloatArray
    inv_inertia: FloatArray
    k_eta: float
    k_m: float
    rotor_speed_min: float
    rotor_speed_max: float
    rotor_pos: FloatArray
    f_to_TM: FloatArray
    TM_to_f: FloatArray
    g: float = GRAVITY

    @classmethod
    def from_quad_params(cls, quad_params: Mapping[str, Any]) -> VehicleModel:
        """The model of RotorPy's vehicle dict (``rotorpy/vehicles/*_params.py``).

        Raises
        ------
        ValueError
            A missing key, not 4 rotors, a non-positive mass, coefficient or inertia.
        """
        if not isinstance(quad_params, Mapping):
            raise TypeError("Parameter quad_params must be a mapping (RotorPy's quad_params), "
                            f"got {type(quad_params).__name__}")
        missing = [k for k in _REQUIRED if k not in quad_params]
        if missing:
            raise ValueError(f"Parameter quad_params is missing keys {missing}")
        if int(quad_params["num_rotors"]) != 4:
            raise ValueError("Parameter quad_params['num_rotors'] must be 4, got "
                             f"{quad_params['num_rotors']!r}")
        mass = float(quad_params["mass"])
        if not (math.isfinite(mass) and mass > 0):
            raise ValueError(f"Parameter quad_params['mass'] must be > 0 (kg), got {mass!r}")

        def get(k: str) -> float:
            return float(quad_params.get(k, 0.0))

        J = np.array([[get("Ixx"), get("Ixy"), get("Ixz")], [get("Ixy"), get("Iyy"), get("Iyz")],
                      [get("Ixz"), get("Iyz"), get("Izz")]])
        if not np.all(np.isfinite(J)) or np.any(np.linalg.eigvalsh(J) <= 0):
            raise ValueError("Parameter quad_params inertia (Ixx .. Iyz) must be positive "
                             f"definite, got {J.tolist()}")
        k_eta, k_m = float(quad_params["k_eta"]), float(quad_params["k_m"])
        if not (k_eta > 0 and k_m > 0):
            raise ValueError(f"Parameter quad_params['k_eta'] and ['k_m'] must be > 0, got "
                             f"{k_eta!r}, {k_m!r}")
        lo, hi = float(quad_params["rotor_speed_min"]), float(quad_params["rotor_speed_max"])
        if not 0.0 <= lo < hi:
            raise ValueError("Parameter quad_params rotor_speed_min/max must satisfy "
                             f"0 <= min < max (rad/s), got {lo!r}, {hi!r}")
        pos = np.array([np.asarray(p, dtype=float) for p in quad_params["rotor_pos"].values()])
        dirs = np.asarray(quad_params["rotor_directions"], dtype=float)
        if pos.shape != (4, 3) or dirs.shape != (4,):
            raise ValueError("Parameter quad_params['rotor_pos'] must hold 4 vectors of shape "
                             f"(3,) and ['rotor_directions'] 4 signs, got {pos.shape}, "
                             f"{dirs.shape}")
        # RotorPy's allocation: thrust along body z, moment r_i x (0, 0, f_i), yaw
        # (k_m / k_eta) * direction_i * f_i
        moments_xy = np.array([cross(r, E3)[:2] for r in pos]).T
        f_to_TM = np.vstack([np.ones((1, 4)), moments_xy, (k_m / k_eta) * dirs[None, :]])
        return cls(mass=mass, inertia=J, inv_inertia=np.linalg.inv(J), k_eta=k_eta, k_m=k_m,
                   rotor_speed_min=lo, rotor_speed_max=hi, rotor_pos=pos, f_to_TM=f_to_TM,
                   TM_to_f=np.linalg.inv(f_to_TM))

    @property
    def hover_speed(self) -> float:
        """``sqrt(m g / (4 k_eta))``, rad/s."""
        return math.sqrt(self.mass * self.g / (4.0 * self.k_eta))

    def motor_speeds(self, thrust: float, moment: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Rotor speeds realising a collective thrust (N) and body moment (N m, (3,)).

        Returns
        -------
        speeds : ndarray, shape (4,)
            rad/s, rotor thrusts clipped at 0 and speeds clipped to the rotor limits.
        rotor_thrusts : ndarray, shape (4,)
            The unclipped rotor thrusts, N.
        """
        f = self.TM_to_f @ np.array([thrust, moment[0], moment[1], moment[2]])
        w = np.sqrt(np.maximum(f, 0.0) / self.k_eta)
        return np.clip(w, self.rotor_speed_min, self.rotor_speed_max), f

    def wrench_from_speeds(self, speeds_sq: FloatArray) -> FloatArray:
        """``[thrust (N), moment (N m)]`` of squared rotor speeds ((rad/s)^2, (4,)), (4,)."""
        return self.f_to_TM @ (self.k_eta * np.asarray(speeds_sq, dtype=float))


def _vec3(d: Mapping[str, Any], key: str, where: str) -> FloatArray:
    v = np.asarray(d[key], dtype=float)
    if v.shape != (3,):
        raise ValueError(f"Parameter {where}[{key!r}] has shape {v.shape} but should be (3,)")
    return v


def read_state(state: Mapping[str, Any]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``x`` (m), ``v`` (m/s), ``R`` (3, 3) and ``w`` (rad/s, body) of a RotorPy state dict.

    Raises
    ------
    ValueError
        A missing key or a wrong shape.
    """
    for key in ("x", "v", "q", "w"):
        if key not in state:
            raise ValueError(f"Parameter state is missing key {key!r}")
    return (_vec3(state, "x", "state"), _vec3(state, "v", "state"), quat_to_rot(state["q"]),
            _vec3(state, "w", "state"))


def read_flat(flat: Mapping[str, Any]) -> tuple[Any, ...]:
    """A RotorPy flat output: ``x, x_dot, x_ddot, x_dddot, x_ddddot`` (each (3,), m, m/s, ...,
    m/s^4; missing derivatives above the acceleration are 0) and ``yaw, yaw_dot, yaw_ddot``
    (rad, rad/s, rad/s^2).

    Raises
    ------
    ValueError
        A missing ``x``, ``x_dot`` or ``x_ddot``, or a wrong shape.
    """
    for key in ("x", "x_dot", "x_ddot"):
        if key not in flat:
            raise ValueError(f"Parameter flat_output is missing key {key!r}")
    vecs = [_vec3(flat, k, "flat_output") if k in flat else np.zeros(3)
            for k in ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")]
    yaws = [float(flat.get(k, 0.0)) for k in ("yaw", "yaw_dot", "yaw_ddot")]
    return (*vecs, *yaws)


def command_dict(model: VehicleModel, thrust: float, moment: FloatArray, R_des: FloatArray,
                 w_des: FloatArray, v_des: FloatArray, acc_des: FloatArray) -> dict[str, Any]:
    """The command dict of RotorPy's ``SE3Control.update``.

    Parameters
    ----------
    model : VehicleModel
    thrust : float
        Collective thrust, N.
    moment : ndarray, shape (3,)
        Body moment, N m.
    R_des : ndarray, shape (3, 3)
        Desired attitude.
    w_des : ndarray, shape (3,)
        Desired body rates, rad/s.
    v_des : ndarray, shape (3,)
        Reference velocity, m/s (RotorPy's ``cmd_v``).
    acc_des : ndarray, shape (3,)
        Desired mass-normalised thrust vector, world frame, m/s^2.

    Returns
    -------
    dict
        ``cmd_motor_speeds`` (4,) rad/s, ``cmd_motor_thrusts`` (4,) N, ``cmd_thrust`` N,
        ``cmd_moment`` (3,) N m, ``cmd_q`` (4,), ``cmd_w`` (3,), ``cmd_v`` (3,),
        ``cmd_acc`` (3,).
    """
    speeds, rotor_f = model.motor_speeds(thrust, moment)
    return {"cmd_motor_speeds": speeds, "cmd_motor_thrusts": rotor_f,
            "cmd_thrust": float(thrust), "cmd_moment": np.array(moment, dtype=float),
            "cmd_q": rot_to_quat(R_des), "cmd_w": np.array(w_des, dtype=float),
            "cmd_v": np.array(v_des, dtype=float), "cmd_acc": np.array(acc_des, dtype=float)}

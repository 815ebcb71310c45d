"""Helpers of the stress tests (importable as ``flight_helpers`` from this folder): RotorPy
states, a disturbed vehicle and a flight of any RotorPy controller on a RotorPy reference."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from lagmpc_quadrotor.rotorpy.baselines._so3 import attitude_error, quat_to_rot
from lagmpc_quadrotor.rotorpy.disturbed import DisturbedMultirotor
from lagmpc_quadrotor.rotorpy.flight import FlightRecord, fly

__all__ = ["axis_angle", "circle_flat", "fly_reference", "hover_flat", "hover_state",
           "hummingbird", "psi_of"]


def hummingbird() -> dict[str, Any]:
    """RotorPy's Hummingbird parameters (a fresh copy)."""
    from rotorpy.vehicles.hummingbird_params import quad_params

    return copy.deepcopy(quad_params)


def hover_state(qp: dict[str, Any], *, q=(0.0, 0.0, 0.0, 1.0), v=(0.0, 0.0, 0.0),
                rotor_speeds: Any = None) -> dict[str, Any]:
    """A RotorPy state at the origin, rotors at hover speed unless given (rad/s)."""
    if rotor_speeds is None:
        rotor_speeds = np.full(4, np.sqrt(qp["mass"] * 9.81 / (4.0 * qp["k_eta"])))
    return {"x": np.zeros(3), "v": np.array(v, float), "q": np.array(q, float),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.array(rotor_speeds, float)}


def hover_flat(t: float) -> dict[str, Any]:
    """Hold the origin."""
    z = np.zeros(3)
    return {"x": z, "x_dot": z, "x_ddot": z, "x_dddot": z, "x_ddddot": z, "yaw": 0.0,
            "yaw_dot": 0.0, "yaw_ddot": 0.0}


def circle_flat(t: float, radius: float = 2.0, freq: float = 0.2) -> dict[str, Any]:
    """The benchmark circle (centre (-R, 0, 0), through the origin at t = 0)."""
    from lagmpc_quadrotor.studies.stress.references import BenchmarkCircle

    return BenchmarkCircle(radius, freq).flat_output(t)


def axis_angle(axis: Any, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about ``axis``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def fly_reference(qp: dict[str, Any], controller: Any, flat: Any, duration: float, *,
                  state: dict[str, Any] | None = None, force: Any = None, torque: Any = None,
                  aero: bool = False, delay_steps: int = 0,
                  stop_at_flip: bool = True) -> FlightRecord:
    """Fly ``controller`` at 100 Hz on the vehicle ``qp`` (a constant external force, world
    frame, and torque, body frame, if given)."""
    s0 = hover_state(qp) if state is None else state
    veh = DisturbedMultirotor(qp, initial_state=s0, aero=aero)
    dist = None
    if force is not None or torque is not None:
        f = np.zeros(3) if force is None else np.asarray(force, float)
        m = np.zeros(3) if torque is None else np.asarray(torque, float)
        dist = lambda t: (f, m)  # noqa: E731
    return fly(veh, controller, flat, initial_state=s0, duration=duration, disturbance=dist,
               delay_steps=delay_steps, stop_at_flip=stop_at_flip)


def psi_of(rec: FlightRecord, R_d: np.ndarray) -> np.ndarray:
    """Lee's attitude error function against a fixed ``R_d`` per sample."""
    return np.array([attitude_error(quat_to_rot(q), R_d)[1] for q in rec.q])


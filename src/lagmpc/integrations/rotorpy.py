"""Fly lagmpc in RotorPy (``rotorpy==3.0.0``, ``pip install lagmpc[rotorpy]``).

Conventions
-----------
lagmpc (the seed paper): world NED, body FRD, ZYX Euler angles ``[phi, theta, psi]``, state
``X = [x, y, z, xd, yd, zd, phi, theta, psi, phid, thetad, psid]``
(:data:`~lagmpc.quadrotor.linearize.STATE_NAMES`; *Euler-angle* rates), input
``u = [T - m g, tau_phi, tau_theta, tau_psi]`` (N, N m), rotor speeds in rpm.

RotorPy: world z up (gravity along ``-z``), body FLU, attitude quaternion ``q = [i, j, k, w]``
(body to world), body rates ``state['w']`` (rad/s, FLU), collective thrust ``cmd_thrust`` (N)
and body moments ``cmd_moment`` (N m, FLU), rotor speeds in rad/s.

The two are related by the 180 degree rotation about x, ``M = diag(1, -1, -1)``, applied to the
world *and* the body frame: RotorPy's world axes are ``(x, -y, -z)`` of ours (x north, y west,
z up; RotorPy does not name its horizontal axes) and its body axes are ``(x_b, -y_b, -z_b)``.
Hence ``R_rotorpy = M R M``, RotorPy's ZYX Euler angles are ``(phi, -theta, -psi)``, body rates
``(p, -q, -r)``, moments ``(tau_phi, -tau_theta, -tau_psi)`` and rotor ``i`` sits at ``M r_i``
with reaction-torque direction ``-s_i``. The hover linearisations agree: ours
``xdd = -g theta, ydd = g phi``; RotorPy's ``xdd = g theta', ydd' = -g phi'``.

Contents
--------
* conversions (each with its inverse): :func:`euler_to_quaternion`,
  :func:`quaternion_to_euler`, :func:`euler_rates_to_body_rates`,
  :func:`body_rates_to_euler_rates`, :func:`state_to_rotorpy`, :func:`state_from_rotorpy`,
  :func:`wrench_to_rotorpy`, :func:`wrench_from_rotorpy`, :func:`quad_params_from`,
  :func:`params_from_quad_params`;
* :class:`RotorPyTrajectory`: a lagmpc trajectory as a RotorPy trajectory (``update(t)``);
* :class:`LagMPCController`: any lagmpc controller as a RotorPy controller
  (``update(t, state, flat_output)``), run at its own sampling period with a zero-order hold;
* :class:`RotorPyPlant`: RotorPy's ``rotorpy.vehicles.multirotor.Multirotor`` as a lagmpc
  :class:`~lagmpc.sim.protocols.Plant` (``reset``, ``state``, ``step(u)``, ``dt``), so
  :func:`~lagmpc.sim.simulate.simulate` and every scenario command run on it
  (``--set plant=rotorpy``).

Examples
--------
Our controller in RotorPy's own loop (10 Hz controller, 100 Hz simulator, zero-order hold)::

    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor
    from lagmpc.integrations.rotorpy import (LagMPCController, RotorPyTrajectory,
                                             quad_params_from, state_to_rotorpy)
    params = QuadrotorParams(motor_time_constant=0.005, frame="x")
    traj = Helix()
    mpc = LaguerreMPC(discrete_hover_model(params, 0.1), a=0.5, N=10, Np=100, Q=np.eye(4),
                      R=0.1, input_bounds=input_bounds(params), preview=True)
    vehicle = Multirotor(quad_params_from(params), control_abstraction="cmd_ctbm",
                         initial_state=state_to_rotorpy(np.zeros(12), params))
    env = Environment(vehicle=vehicle, controller=LagMPCController(mpc, params, traj),
                      trajectory=RotorPyTrajectory(traj), sim_rate=100)
    result = env.run(t_final=30, terminate=False)

The same run through lagmpc's harness (same metrics as our plants)::

    lagmpc simulate paper-helix --set plant=rotorpy --set vehicle.motor_time_constant=0.005
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import FloatArray, as_float_array
from ..quadrotor.params import FRAMES, QuadrotorParams
from ..quadrotor.trajectories import Trajectory

__all__ = [
    "RPM_TO_RAD_S",
    "LagMPCController",
    "RotorPyAero",
    "RotorPyPlant",
    "RotorPyTrajectory",
    "body_rates_to_euler_rates",
    "euler_rates_to_body_rates",
    "euler_to_quaternion",
    "params_from_quad_params",
    "quad_params_from",
    "quaternion_to_euler",
    "rotor_order",
    "state_from_rotorpy",
    "state_to_rotorpy",
    "wrench_from_rotorpy",
    "wrench_to_rotorpy",
]

RPM_TO_RAD_S = math.pi / 30.0
"""1 rpm in rad/s."""
ROTORPY_GRAVITY = 9.81
"""RotorPy's gravity, m/s^2 (hard-coded in its Multirotor)."""
_M = np.array([1.0, -1.0, -1.0])  # diag of the 180-degree rotation about x


def _require_rotorpy() -> Any:
    try:
        import rotorpy
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "lagmpc.integrations.rotorpy needs RotorPy: pip install 'lagmpc[rotorpy]' "
            "(rotorpy==3.0.0)") from exc
    return rotorpy


# ---------------------------------------------------------------------------- attitude
def _rot_ours(phi: float, th: float, psi: float) -> FloatArray:
    """R of eq. 2 (ZYX, body FRD -> world NED)."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(th), math.sin(th),
                              math.cos(psi), math.sin(psi))
    return np.array([
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ])


def euler_to_quaternion(euler: Any) -> FloatArray:
    """Our ZYX Euler angles (NED/FRD, rad) -> RotorPy's quaternion ``[i, j, k, w]``.

    Parameters
    ----------
    euler : array_like, shape (3,)
        ``[phi, theta, psi]``, rad.

    Returns
    -------
    ndarray, shape (4,)
        Unit quaternion (FLU body to z-up world), scalar last, with ``w >= 0``.
    """
    e = as_float_array("euler", euler, shape=(3,))
    # RotorPy's ZYX angles are (phi, -theta, -psi); q = qz(yaw) qy(pitch) qx(roll)
    hr, hp, hy = 0.5 * e[0], -0.5 * e[1], -0.5 * e[2]
    cr, sr, cp, sp, cy, sy = (math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp),
                              math.cos(hy), math.sin(hy))
    q = np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])
    return -q if q[3] < 0 else q


def quaternion_to_euler(quat: Any) -> FloatArray:
    """RotorPy's quaternion ``[i, j, k, w]`` -> our ZYX Euler angles ``[phi, theta, psi]`` (rad).

    The quaternion is normalised first. ``theta`` is in ``[-pi/2, pi/2]``, ``phi`` and ``psi``
    in ``(-pi, pi]``; at ``|theta| = pi/2`` (gimbal lock) the split of phi and psi is arbitrary.

    Parameters
    ----------
    quat : array_like, shape (4,)

    Returns
    -------
    ndarray, shape (3,)
    """
    q = as_float_array("quat", quat, shape=(4,))
    n = float(np.linalg.norm(q))
    if not n > 0:
        raise ValueError(f"Parameter quat must be a non-zero quaternion, got {q}")
    x, y, z, w = q / n
    # rotation matrix of RotorPy's quaternion, then ours = M R M (elementwise signs)
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]) * np.outer(_M, _M)
    phi = math.atan2(R[2, 1], R[2, 2])
    theta = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    psi = math.atan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def _J(phi: float, th: float) -> FloatArray:
    """Eq. 3: FRD body rates = J @ Euler-angle rates."""
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
    return np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])


def euler_rates_to_body_rates(euler: Any, euler_rates: Any) -> FloatArray:
    """Our Euler-angle rates (rad/s) -> RotorPy's FLU body rates ``state['w']`` (rad/s).

    Parameters
    ----------
    euler, euler_rates : array_like, shape (3,)
        ``[phi, theta, psi]`` (rad) and ``[phid, thetad, psid]`` (rad/s).

    Returns
    -------
    ndarray, shape (3,)
    """
    e = as_float_array("euler", euler, shape=(3,))
    zd = as_float_array("euler_rates", euler_rates, shape=(3,))
    return _M * (_J(e[0], e[1]) @ zd)


def body_rates_to_euler_rates(euler: Any, body_rates: Any) -> FloatArray:
    """RotorPy's FLU body rates (rad/s) -> our Euler-angle rates (rad/s).

    Singular at ``|theta| = pi/2``.

    Parameters
    ----------
    euler : array_like, shape (3,)
        Our ``[phi, theta, psi]``, rad.
    body_rates : array_like, shape (3,)
        RotorPy's ``state['w']``, rad/s.

    Returns
    -------
    ndarray, shape (3,)
    """
    e = as_float_array("euler", euler, shape=(3,))
    w = as_float_array("body_rates", body_rates, shape=(3,))
    return np.asarray(np.linalg.solve(_J(e[0], e[1]), _M * w), dtype=np.float64)


# ---------------------------------------------------------------------------- state
def state_to_rotorpy(X: Any, params: QuadrotorParams, *,
                     rotor_speeds: Any = None) -> dict[str, FloatArray]:
    """Our 12-state -> a RotorPy state dict (``x, v, q, w, wind, rotor_speeds``).

    Parameters
    ----------
    X : array_like, shape (12,)
        ``[x, y, z, xd, yd, zd, phi, theta, psi, phid, thetad, psid]`` (NED/FRD).
    params : QuadrotorParams
        For the default rotor speeds (hover).
    rotor_speeds : array_like, shape (4,), optional
        rpm (default: hover speed ``params.hover_speed``).

    Returns
    -------
    dict
        ``x`` (m), ``v`` (m/s): z-up world; ``q``: ``[i, j, k, w]``; ``w``: FLU body rates
        (rad/s); ``wind``: zeros (m/s); ``rotor_speeds``: rad/s.
    """
    X = as_float_array("X", X, shape=(12,))
    _check_params(params)
    w_rpm = (np.full(4, params.hover_speed) if rotor_speeds is None
             else as_float_array("rotor_speeds", rotor_speeds, shape=(4,)))
    return {
        "x": _M * X[0:3],
        "v": _M * X[3:6],
        "q": euler_to_quaternion(X[6:9]),
        "w": euler_rates_to_body_rates(X[6:9], X[9:12]),
        "wind": np.zeros(3),
        "rotor_speeds": w_rpm * RPM_TO_RAD_S,
    }


def state_from_rotorpy(state: Mapping[str, Any]) -> FloatArray:
    """A RotorPy state dict (``x, v, q, w``) -> our 12-state (NED/FRD, Euler-angle rates).

    Parameters
    ----------
    state : mapping
        With keys ``x`` (3,), ``v`` (3,), ``q`` (4,) ``[i, j, k, w]`` and ``w`` (3,).

    Returns
    -------
    ndarray, shape (12,)
    """
    if not isinstance(state, Mapping):
        raise TypeError(f"Parameter state must be a mapping, got {type(state).__name__}")
    for k in ("x", "v", "q", "w"):
        if k not in state:
            raise ValueError(f"Parameter state lacks key {k!r} (needs x, v, q, w)")
    euler = quaternion_to_euler(state["q"])
    X = np.empty(12)
    X[0:3] = _M * as_float_array("state['x']", state["x"], shape=(3,))
    X[3:6] = _M * as_float_array("state['v']", state["v"], shape=(3,))
    X[6:9] = euler
    X[9:12] = body_rates_to_euler_rates(euler, state["w"])
    return X


def wrench_to_rotorpy(u: Any, params: QuadrotorParams) -> tuple[float, FloatArray]:
    """Our input ``[T - m g, tau_phi, tau_theta, tau_psi]`` -> RotorPy's ``(cmd_thrust,
    cmd_moment)``: total thrust (N, ``T = u_1 + m g``) and FLU body moments (N m), shape (3,).
    """
    u = as_float_array("u", u, shape=(4,))
    _check_params(params)
    return float(u[0] + params.weight), _M * u[1:]


def wrench_from_rotorpy(thrust: float, moment: Any, params: QuadrotorParams) -> FloatArray:
    """RotorPy's total thrust (N) and FLU moments (N m) -> our ``u`` (N, N m), shape (4,)."""
    m = as_float_array("moment", moment, shape=(3,))
    _check_params(params)
    return np.concatenate([[float(thrust) - params.weight], _M * m])


def _check_params(params: Any) -> None:
    if not isinstance(params, QuadrotorParams):
        raise TypeError(f"Parameter params must be QuadrotorParams, got {type(params).__name__}")


# ---------------------------------------------------------------------------- vehicle
@dataclass(frozen=True)
class RotorPyAero:
    """RotorPy's aerodynamic model (``Multirotor(aero=True)``), its units and names.

    Parameters
    ----------
    c_D : tuple of 3 float
        Parasitic (frame) drag ``c_Dx, c_Dy, c_Dz``, N/(m/s)^2: force
        ``-|v_a| diag(c_D) v_a`` on the body-frame airspeed ``v_a``.
    k_d : float
        Rotor drag (H force), N/(rad/s * m/s): ``-w_i k_d v_a,xy`` at each hub.
    k_z : float
        Induced inflow, same units, along the rotor axis.
    k_h : float
        Translational lift, N/(m/s)^2.
    k_flap : float
        Flapping moment, N m/(rad/s * m/s).

    Examples
    --------
    RotorPy's Hummingbird values: ``RotorPyAero(c_D=(0.5e-2, 0.5e-2, 1e-2), k_d=1.19e-4,
    k_z=2.32e-4, k_h=3.39e-3)``.
    """

    c_D: tuple[float, float, float] = (0.0, 0.0, 0.0)
    k_d: float = 0.0
    k_z: float = 0.0
    k_h: float = 0.0
    k_flap: float = 0.0

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in self.c_D)
        if len(c) != 3 or not all(math.isfinite(v) and v >= 0 for v in c):
            raise ValueError(f"Parameter c_D must be 3 finite numbers >= 0, got {self.c_D!r}")
        object.__setattr__(self, "c_D", c)
        for name in ("k_d", "k_z", "k_h", "k_flap"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f"Parameter {name} must be a finite number >= 0, got {v!r}")


def quad_params_from(params: QuadrotorParams, aero: RotorPyAero | None = None
                     ) -> dict[str, Any]:
    """Our vehicle -> RotorPy's ``quad_params`` dict (the keys its Multirotor/SE3Control read).

    Units: ``k_eta = k_f (30/pi)^2`` N/(rad/s)^2, ``k_m`` likewise, rotor speed limits in rad/s
    (``0 .. omega_max pi/30``), ``tau_m`` = ``motor_time_constant`` (s). Rotor ``i`` keeps its
    number; its position is ``M r_i`` (FLU) and its direction ``-s_i`` (module docstring).

    Raises
    ------
    ValueError
        ``motor_time_constant == 0`` (RotorPy divides by ``tau_m``; use e.g. 0.005 s in both
        simulators) or ``gravity != 9.81`` (RotorPy's value is hard-coded).
    """
    _check_params(params)
    aero = RotorPyAero() if aero is None else aero
    if not isinstance(aero, RotorPyAero):
        raise TypeError(f"Parameter aero must be RotorPyAero or None, got {type(aero).__name__}")
    if not params.motor_time_constant > 0:
        raise ValueError(
            "Parameter params.motor_time_constant must be > 0 for RotorPy (its motor model "
            "divides by tau_m); use e.g. 0.005 s in both simulators")
    if params.gravity != ROTORPY_GRAVITY:
        raise ValueError(
            f"Parameter params.gravity = {params.gravity} but RotorPy uses {ROTORPY_GRAVITY}")
    to_rad2 = (30.0 / math.pi) ** 2  # N/rpm^2 -> N/(rad/s)^2
    pos = params.rotor_positions() * _M
    return {
        "mass": params.mass,
        "Ixx": params.I_xx, "Iyy": params.I_yy, "Izz": params.I_zz,
        "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_radius": 0.1,
        "rotor_pos": {f"r{i + 1}": pos[i].copy() for i in range(4)},
        "rotor_directions": -params.rotor_spin,
        "rI": np.zeros(3),
        "c_Dx": aero.c_D[0], "c_Dy": aero.c_D[1], "c_Dz": aero.c_D[2],
        "k_eta": params.k_f * to_rad2,
        "k_m": params.k_m * to_rad2,
        "k_d": aero.k_d, "k_z": aero.k_z, "k_h": aero.k_h, "k_flap": aero.k_flap,
        "tau_m": params.motor_time_constant,
        "rotor_speed_min": 0.0,
        "rotor_speed_max": params.max_rotor_speed * RPM_TO_RAD_S,
        "motor_noise_std": 0.0,
    }


def params_from_quad_params(quad_params: Mapping[str, Any], *, frame: str | None = None
                            ) -> QuadrotorParams:
    """RotorPy's ``quad_params`` -> our :class:`QuadrotorParams` (inverse of
    :func:`quad_params_from`; the drag terms are not part of our vehicle).

    Parameters
    ----------
    quad_params : mapping
        RotorPy's vehicle dict (e.g. ``rotorpy.vehicles.hummingbird_params.quad_params``).
        Products of inertia must be 0 and ``rotor_speed_min`` 0. The rotors may be numbered
        differently from ours (RotorPy's Hummingbird and Crazyflie start front-left): the
        layout must match one of our frames up to the numbering, rotor by rotor in position
        and spin direction; :func:`rotor_order` gives the correspondence.
    frame : {"paper", "x", "+"}, optional
        Our frame to express the layout in. ``"paper"`` with arm ``l`` and ``"x"`` with arm
        ``sqrt(2) l`` are the same vehicle (rotors at ``(+-l, +-l)``); by default an X layout
        is read as ``"x"`` (RotorPy's convention) and an axis layout as ``"+"``.

    Raises
    ------
    ValueError
        A layout, direction, product of inertia or speed limit we cannot represent.
    """
    if not isinstance(quad_params, Mapping):
        raise TypeError("Parameter quad_params must be a mapping (RotorPy's quad_params)")
    for k in ("Ixy", "Iyz", "Ixz"):
        if float(quad_params.get(k, 0.0)) != 0.0:
            raise ValueError(f"Parameter quad_params[{k!r}] must be 0 (diagonal inertia)")
    if float(quad_params.get("rotor_speed_min", 0.0)) != 0.0:
        raise ValueError("Parameter quad_params['rotor_speed_min'] must be 0")
    if int(quad_params.get("num_rotors", 4)) != 4:
        raise ValueError("Parameter quad_params['num_rotors'] must be 4")
    pos, _ = _rotorpy_layout(quad_params)
    x1, y1 = float(np.abs(pos[:, 0]).max()), float(np.abs(pos[:, 1]).max())
    if frame is None:
        frame = "+" if np.any(np.abs(pos[:, 1]) < 1e-12 * max(x1, y1)) else "x"
    if frame not in FRAMES:
        raise ValueError(f"Parameter frame must be one of {FRAMES} or None, got {frame!r}")
    arm = x1 if frame in ("paper", "+") else math.hypot(x1, y1)
    from_rad2 = (math.pi / 30.0) ** 2
    out = QuadrotorParams(
        mass=float(quad_params["mass"]), gravity=ROTORPY_GRAVITY, arm_length=arm,
        k_f=float(quad_params["k_eta"]) * from_rad2, k_m=float(quad_params["k_m"]) * from_rad2,
        I_xx=float(quad_params["Ixx"]), I_yy=float(quad_params["Iyy"]),
        I_zz=float(quad_params["Izz"]),
        max_rotor_speed=float(quad_params["rotor_speed_max"]) / RPM_TO_RAD_S,
        motor_time_constant=float(quad_params["tau_m"]), frame=frame)
    rotor_order(out, quad_params)  # raises when the layout is not this frame
    return out


def _rotorpy_layout(quad_params: Mapping[str, Any]) -> tuple[FloatArray, FloatArray]:
    """RotorPy's rotor positions and spins in our FRD convention, shapes (4, 3), (4,)."""
    rp = quad_params["rotor_pos"]
    keys = list(rp)
    if len(keys) != 4:
        raise ValueError("Parameter quad_params['rotor_pos'] must have 4 rotors")
    pos = np.array([np.asarray(rp[k], dtype=float) for k in keys]) * _M
    spin = -np.asarray(quad_params["rotor_directions"], dtype=float)
    if spin.shape != (4,):
        raise ValueError("Parameter quad_params['rotor_directions'] must have shape (4,)")
    return pos, spin


def rotor_order(params: QuadrotorParams, quad_params: Mapping[str, Any]) -> tuple[int, ...]:
    """For each of our rotors ``i``, the index of the RotorPy rotor at the same place with the
    same spin (``(0, 1, 2, 3)`` for :func:`quad_params_from`'s output).

    Raises
    ------
    ValueError
        When the layouts differ (position to 1e-9 relative, or spin direction).
    """
    _check_params(params)
    pos, spin = _rotorpy_layout(quad_params)
    ours, s = params.rotor_positions(), params.rotor_spin
    tol = 1e-9 * params.arm_length
    order = []
    for i in range(4):
        hit = [j for j in range(4)
               if np.abs(pos[j] - ours[i]).max() <= tol and spin[j] == s[i]]
        if len(hit) != 1:
            raise ValueError(
                f"Parameter quad_params rotor layout {pos.tolist()} (spins {spin.tolist()}, "
                f"FRD) is not a {params.frame!r} frame with arm {params.arm_length:g} m: our "
                f"rotor {i + 1} at {ours[i].tolist()} with spin {s[i]:+g} has no match")
        order.append(hit[0])
    return tuple(order)


# ---------------------------------------------------------------------------- trajectory
def _as_reference(reference: Any) -> Callable[[FloatArray], FloatArray]:
    if isinstance(reference, Trajectory):
        return reference.outputs
    if callable(reference):
        return reference
    raise TypeError("Parameter reference must be a lagmpc Trajectory or a callable "
                    "reference(t) -> (K, q)")


class RotorPyTrajectory:
    """A lagmpc :class:`~lagmpc.quadrotor.trajectories.Trajectory` as a RotorPy trajectory.

    ``update(t)`` returns RotorPy's flat-output dict in its z-up world: ``x`` (m), ``x_dot``,
    ``x_ddot``, ``x_dddot`` (m/s^k; ours times ``M``), ``x_ddddot`` (zeros: our trajectories
    carry derivatives up to jerk), ``yaw = -psi``, ``yaw_dot = -psid``, ``yaw_ddot = 0``.

    Parameters
    ----------
    trajectory : Trajectory
    """

    def __init__(self, trajectory: Trajectory) -> None:
        if not isinstance(trajectory, Trajectory):
            raise TypeError("Parameter trajectory must be a lagmpc Trajectory, got "
                            f"{type(trajectory).__name__}")
        self.trajectory = trajectory

    def update(self, t: float) -> dict[str, Any]:
        """Flat outputs at time ``t`` (s)."""
        s = self.trajectory.sample(np.array([float(t)]))
        return {
            "x": _M * s.position[0], "x_dot": _M * s.velocity[0],
            "x_ddot": _M * s.acceleration[0], "x_dddot": _M * s.jerk[0],
            "x_ddddot": np.zeros(3),
            "yaw": float(-s.yaw[0]), "yaw_dot": float(-s.yaw_rate[0]), "yaw_ddot": 0.0,
        }


# ---------------------------------------------------------------------------- controller
class LagMPCController:
    """Any lagmpc controller as a RotorPy controller (``update(t, state, flat_output)``).

    The wrapped controller runs at its own period ``dt``: at the first call with
    ``t >= k dt`` it computes ``u(k)`` from the converted state and the reference, and the
    command is held (zero-order hold) for the calls until ``(k+1) dt``. RotorPy's ``sim_rate``
    should be a multiple of ``1/dt`` so that samples fall on its steps; a call that skips a
    whole sample raises ``ValueError``.

    Parameters
    ----------
    controller : object
        With ``step(x, r) -> result`` (``result.u`` = ``[T - m g, tau_phi, tau_theta,
        tau_psi]``), ``preview`` (bool) and ``Np``; e.g.
        :class:`~lagmpc.control.laguerre_mpc.LaguerreMPC`.
    params : QuadrotorParams
        The vehicle flown (mass for ``T = u_1 + m g``, mixer for ``cmd_motor_speeds``).
    reference : Trajectory or callable, optional
        Our reference in NED, ``reference(t) -> (K, q)`` (a Trajectory uses its ``outputs``).
        In preview mode the window ``r(t_{k+1}) .. r(t_{k+Np})``, shape ``(Np, q)``, is built
        from it here. Without it the current ``flat_output`` is used (set-point mode only).
    dt : float, optional
        The controller's period, s (default ``controller.plant.dt``).
    thrust : {"deviation", "total"}
        What ``result.u[0]`` is: ``T - m g`` (default; lagmpc's quadrotor model, the adapter
        adds ``m g``) or the total thrust ``T`` (N) of a controller that outputs physical
        units.
    rotor_order : sequence of 4 int, optional
        RotorPy's index of each of our rotors (:func:`rotor_order`), to emit
        ``cmd_motor_speeds`` in the numbering of a RotorPy vehicle that differs from ours
        (e.g. its Hummingbird). Default: ours.

    Attributes
    ----------
    results : list
        The controller's step results, one per sample.
    sample_times : list of float
        ``t_k`` of each sample, s.

    Notes
    -----
    The returned dict has RotorPy's keys: ``cmd_thrust`` (N), ``cmd_moment`` (N m, FLU) for
    ``control_abstraction='cmd_ctbm'``; ``cmd_motor_speeds`` (rad/s, allocated through the
    frame's mixer, signed square root as RotorPy does) and ``cmd_motor_thrusts`` (N) for the
    motor abstractions; ``cmd_q`` (the current attitude), ``cmd_w``, ``cmd_v``, ``cmd_acc``
    (zeros) are placeholders that RotorPy's Environment records.
    """

    def __init__(self, controller: Any, params: QuadrotorParams, reference: Any = None, *,
                 dt: float | None = None, thrust: str = "deviation",
                 rotor_order: Any = None) -> None:
        order = (0, 1, 2, 3) if rotor_order is None else tuple(int(i) for i in rotor_order)
        if sorted(order) != [0, 1, 2, 3]:
            raise ValueError(f"Parameter rotor_order must be a permutation of 0..3, got {order}")
        self._order = list(order)
        if thrust not in ("deviation", "total"):
            raise ValueError(f"Parameter thrust must be 'deviation' or 'total', got {thrust!r}")
        self.thrust = thrust
        if not callable(getattr(controller, "step", None)):
            raise TypeError("Parameter controller must have step(x, r) -> result with .u")
        _check_params(params)
        self.controller = controller
        self.params = params
        self.reference = None if reference is None else _as_reference(reference)
        self.preview = bool(getattr(controller, "preview", False))
        self.Np = int(getattr(controller, "Np", 1))
        if self.preview and self.reference is None:
            raise ValueError("Parameter reference is required for a preview controller: the "
                             "window r(k+1..k+Np) needs the future reference")
        if dt is None:
            dt = float(controller.plant.dt)
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"Parameter dt must be a positive number (s), got {dt!r}")
        self.dt = dt
        self._mix_inv = np.linalg.inv(params.mixer())
        self._k_eta = params.k_f * (30.0 / math.pi) ** 2
        self.reset()

    def reset(self) -> None:
        """Forget the held command and the sample history (the wrapped controller is reset
        too when it has ``reset()``)."""
        if callable(getattr(self.controller, "reset", None)):
            self.controller.reset()
        self._k = -1
        self._u = np.zeros(4)
        self.results: list[Any] = []
        self.sample_times: list[float] = []

    def _reference_at(self, t_k: float, flat_output: Mapping[str, Any] | None) -> FloatArray:
        if self.reference is None:
            if flat_output is None:
                raise ValueError("Parameter flat_output is required without a reference")
            p = _M * np.asarray(flat_output["x"], dtype=float)
            return np.array([p[0], p[1], p[2], -float(flat_output["yaw"])])
        if self.preview:
            t: FloatArray = t_k + self.dt * np.arange(1, self.Np + 1, dtype=np.float64)
            r = np.asarray(self.reference(t), dtype=np.float64)
            if r.ndim != 2 or r.shape[0] != self.Np:
                raise ValueError(f"Parameter reference returned shape {r.shape} for {self.Np} "
                                 f"times but should be ({self.Np}, q)")
            return r
        r = np.asarray(self.reference(np.array([t_k])), dtype=np.float64)
        if r.ndim != 2 or r.shape[0] != 1:
            raise ValueError(f"Parameter reference returned shape {r.shape} for 1 time but "
                             "should be (1, q)")
        return r[0]

    def command(self, t: float, X: FloatArray, flat_output: Mapping[str, Any] | None = None
                ) -> FloatArray:
        """Our input ``u = [T - m g, tau]`` (N, N m) held at time ``t`` for our state ``X``
        (runs the controller when a new sample is due), shape (4,)."""
        k = math.floor(float(t) / self.dt + 1e-6)
        if k != self._k:
            if self._k >= 0 and k > self._k + 1:
                raise ValueError(
                    f"RotorPy called the controller at t = {t:g} s, skipping samples of period "
                    f"{self.dt:g} s; set sim_rate to a multiple of {1 / self.dt:g} Hz")
            t_k = k * self.dt
            res = self.controller.step(X, self._reference_at(t_k, flat_output))
            self._u = np.asarray(res.u, dtype=float).copy()
            if self._u.shape != (4,):
                raise ValueError(f"The controller's u has shape {self._u.shape}, expected (4,)")
            if self.thrust == "total":
                self._u[0] -= self.params.weight
            self._k = k
            self.results.append(res)
            self.sample_times.append(t_k)
        return self._u

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any]
               ) -> dict[str, Any]:
        """RotorPy's controller interface: commands for time ``t`` (s) and ``state``."""
        X = state_from_rotorpy(state)
        u = self.command(t, X, flat_output)
        thrust, moment = wrench_to_rotorpy(u, self.params)
        wrench = u.copy()
        wrench[0] += self.params.weight
        w2 = self._mix_inv @ wrench  # rpm^2
        speeds = np.empty(4)
        speeds[self._order] = np.sign(w2) * np.sqrt(np.abs(w2)) * RPM_TO_RAD_S
        return {
            "cmd_thrust": thrust,
            "cmd_moment": moment,
            "cmd_motor_speeds": speeds,
            "cmd_motor_thrusts": self._k_eta * np.sign(speeds) * speeds**2,
            "cmd_q": np.asarray(state["q"], dtype=float).copy(),
            "cmd_w": np.zeros(3),
            "cmd_v": np.zeros(3),
            "cmd_acc": np.zeros(3),
        }


# ---------------------------------------------------------------------------- plant
class RotorPyPlant:
    """RotorPy's Multirotor as a lagmpc Plant: ``step(u)`` holds ``u`` for one period ``dt``.

    Our ``u = [T - m g, tau]`` becomes RotorPy's ``cmd_ctbm`` command (thrust ``u_1 + m g``,
    FLU moments); RotorPy allocates it to rotor speeds through its ``f_to_TM`` matrix (built
    from the same rotor positions as our mixer), clips them to ``[0, omega_max]`` and
    integrates its rigid body, first-order motors and (optionally) aerodynamics with
    ``scipy.integrate.solve_ivp``. The wind profile is evaluated at the start of each of the
    ``steps_per_sample`` RotorPy steps and held over it (as RotorPy's own simulate does).

    Parameters
    ----------
    params : QuadrotorParams
        ``motor_time_constant > 0`` (RotorPy's motor model needs it).
    dt : float
        Control period, s.
    x0 : array_like, shape (12,), optional
        Initial state (default hover at the origin); rotors start at hover speed.
    aero : RotorPyAero, optional
        RotorPy's drag model; ``None`` (default) runs with ``aero=False``.
    wind : array_like of 3 floats or wind profile, optional
        A constant wind velocity in *our* NED world (m/s), or any RotorPy wind profile
        object (``update(t, position) -> (3,)`` in RotorPy's world). Only acts with ``aero``.
    steps_per_sample : int
        RotorPy steps per control period (default 1; more refreshes the wind more often).
    rtol, atol : float
        ``solve_ivp`` tolerances (RK45; RotorPy's defaults are 1e-3/1e-6, which are too loose
        to compare simulators at the 1 % level).

    Attributes
    ----------
    saturated_steps : int
        Periods in which a rotor command was clipped to ``[0, omega_max]``.
    last_applied : ndarray, shape (4,)
        ``[T - m g, tau]`` of the clipped rotor commands (N, N m).
    vehicle : rotorpy.vehicles.multirotor.Multirotor
    """

    n_states = 12
    n_inputs = 4

    def __init__(self, params: QuadrotorParams, dt: float, *, x0: Any = None,
                 aero: RotorPyAero | None = None, wind: Any = None, steps_per_sample: int = 1,
                 rtol: float = 1e-8, atol: float = 1e-10) -> None:
        _require_rotorpy()
        from rotorpy.vehicles.multirotor import Multirotor

        _check_params(params)
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"Parameter dt must be a positive float (s), got {dt!r}")
        if isinstance(steps_per_sample, bool) or not isinstance(steps_per_sample, int) \
                or steps_per_sample < 1:
            raise ValueError(
                f"Parameter steps_per_sample must be an integer >= 1, got {steps_per_sample!r}")
        for name, v in (("rtol", rtol), ("atol", atol)):
            if not (isinstance(v, int | float) and 0 < v < 1):
                raise ValueError(f"Parameter {name} must be in (0, 1), got {v!r}")
        self.params = params
        self.dt = dt
        self.steps_per_sample = steps_per_sample
        self.aero = aero
        self.quad_params = quad_params_from(params, aero)
        if wind is None or hasattr(wind, "update"):
            self.wind_profile = wind
        else:
            from rotorpy.wind.default_winds import ConstantWind

            wv = _M * as_float_array("wind", wind, shape=(3,))
            self.wind_profile = ConstantWind(*wv)
        self.vehicle = Multirotor(
            self.quad_params, initial_state=state_to_rotorpy(np.zeros(12), params),
            control_abstraction="cmd_ctbm", aero=aero is not None, enable_ground=False,
            integrator_kwargs={"method": "RK45", "rtol": rtol, "atol": atol})
        self._mix = params.mixer()
        self._w2_max = params.max_rotor_speed**2
        self.reset(x0)

    def reset(self, x0: Any = None) -> None:
        """Return to ``x0`` (default hover at the origin) with rotors at hover speed."""
        X = np.zeros(12) if x0 is None else as_float_array("x0", x0, shape=(12,))
        self._rp = state_to_rotorpy(X, self.params)
        self.t = 0.0
        self.saturated_steps = 0
        self.last_applied = np.zeros(4)

    @property
    def state(self) -> FloatArray:
        """Our 12-state (NED/FRD, Euler-angle rates), shape (12,)."""
        return state_from_rotorpy(self._rp)

    @property
    def rotorpy_state(self) -> dict[str, FloatArray]:
        """A copy of RotorPy's state dict."""
        return {k: np.array(v, dtype=float) for k, v in self._rp.items()}

    @property
    def rotor_speeds(self) -> FloatArray:
        """Current rotor speeds, rpm, shape (4,)."""
        return np.asarray(self._rp["rotor_speeds"], dtype=float) / RPM_TO_RAD_S

    def step(self, u: Any) -> FloatArray:
        """Apply ``u = [T - m g, tau_phi, tau_theta, tau_psi]`` for one period; return ``X``."""
        u = np.asarray(u, dtype=float)
        if u.shape != (4,):
            raise ValueError(f"Parameter u has shape {u.shape} but should be (4,)")
        if not np.isfinite(u).all():
            raise ValueError(f"Parameter u must be finite, got {u}")
        thrust, moment = wrench_to_rotorpy(u, self.params)
        control = {"cmd_thrust": thrust, "cmd_moment": moment}
        cmd = self.vehicle.get_cmd_motor_speeds(self._rp, control) / RPM_TO_RAD_S
        w2 = np.sign(cmd) * cmd**2
        w2c = np.clip(w2, 0.0, self._w2_max)
        if np.any(w2c != w2):
            self.saturated_steps += 1
        applied = self._mix @ w2c
        applied[0] -= self.params.weight
        self.last_applied = applied
        h = self.dt / self.steps_per_sample
        for _ in range(self.steps_per_sample):
            if self.wind_profile is not None:
                self._rp["wind"] = np.asarray(self.wind_profile.update(self.t, self._rp["x"]),
                                              dtype=float)
            self._rp = self.vehicle.step(self._rp, control, h)
            self.t += h
        return self.state

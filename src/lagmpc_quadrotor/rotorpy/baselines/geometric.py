"""Geometric tracking control on SE(3) (Lee, Leok, McClamroch, CDC 2010).

Written for RotorPy's world frame (z up) and FLU body frame, where
``m dv/dt = f R e3 - m g e3``. The paper writes z down; the 180 degree rotation about x that
maps one to the other flips the sign of ``e3`` in the force law:
``A = -kx ex - kv ev + m g e3 + m xd''``, ``f = A . R e3``, ``b3c = A / |A|``. The attitude law
does not depend on the frame:
``M = -kR eR - kW eW + W x J W - J (hat(W) R^T Rc Wc - R^T Rc Wc')``, with ``Wc`` and ``Wc'``
from the analytic derivatives of ``Rc`` (reference jerk and snap, the model-predicted ``ev'``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ._common import VehicleModel, command_dict, read_flat, read_state
from ._so3 import E3, as_vec3, attitude_error, cross, hat, unit_with_derivatives, vee

__all__ = ["BENCH_INERTIA", "BENCH_MASS", "GeometricController", "GeometricGains",
           "PositionCommand", "attitude_terms", "position_loop"]

BENCH_MASS = 0.826
"""kg: the vehicle of AdaptiveQuadBench (``quad_param/quadrotor.py``) its gains were tuned for."""
BENCH_INERTIA = np.array([0.0047, 0.005, 0.0074])
"""kg m^2: that vehicle's principal moments of inertia."""
_LEE_INERTIA = np.array([0.0820, 0.0845, 0.1377])


@dataclass(frozen=True)
class GeometricGains:
    """Gains of Lee's controller in the paper's (not mass-normalised) units.

    Parameters
    ----------
    kx : float or array_like, shape (3,)
        Position gain, N/m.
    kv : float or array_like, shape (3,)
        Velocity gain, N s/m.
    kR : float or array_like, shape (3,)
        Attitude gain, N m per unit of ``e_R``.
    kW : float or array_like, shape (3,)
        Angular-rate gain, N m s/rad.
    """

    kx: Any
    kv: Any
    kR: Any
    kW: Any

    def __post_init__(self) -> None:
        for name in ("kx", "kv", "kR", "kW"):
            v = as_vec3(getattr(self, name), name)
            if np.any(v < 0):
                raise ValueError(f"Parameter {name} must be >= 0, got {v.tolist()}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @classmethod
    def benchmark(cls, model: VehicleModel) -> GeometricGains:
        """AdaptiveQuadBench's ``GeoControl`` gains, rescaled to ``model``.

        The benchmark uses ``kx = [5, 5, 10]``, ``kv = [4, 4, 8]``, ``kR = 0.3``,
        ``kW = 0.03`` on its 0.826 kg vehicle (J = diag(4.7, 5.0, 7.4) g m^2); they are scaled
        by ``m / 0.826`` and ``J_ii / J_ref,ii`` so that the normalised loop (``kx / m``,
        ``kR / J``) is the benchmark's. On that vehicle they are its values exactly.
        """
        m = model.mass / BENCH_MASS
        j = np.diag(model.inertia) / BENCH_INERTIA
        return cls(np.array([5.0, 5.0, 10.0]) * m, np.array([4.0, 4.0, 8.0]) * m, 0.3 * j,
                   0.03 * j)

    @classmethod
    def lee2010(cls, model: VehicleModel) -> GeometricGains:
        """The gains of Lee et al. 2010, Sec. V: ``kx = 16 m``, ``kv = 5.6 m``, ``kR = 8.81``,
        ``kW = 2.54`` (the last two for J = diag(0.0820, 0.0845, 0.1377) kg m^2, scaled by
        ``J_ii / J_ref,ii``)."""
        j = np.diag(model.inertia) / _LEE_INERTIA
        return cls(16.0 * model.mass, 5.6 * model.mass, 8.81 * j, 2.54 * j)


@dataclass(frozen=True, eq=False)
class PositionCommand:
    """The output of :func:`position_loop`.

    Attributes
    ----------
    f : float
        Collective thrust, N.
    A : ndarray, shape (3,)
        Desired force vector, world frame, N.
    Rc : ndarray, shape (3, 3)
        Attitude command.
    Wc, Wc_dot : ndarray, shape (3,)
        Its body rates (rad/s) and their derivative (rad/s^2), in the commanded frame.
    ex, ev : ndarray, shape (3,)
        Position (m) and velocity (m/s) errors.
    """

    f: float
    A: FloatArray
    Rc: FloatArray
    Wc: FloatArray
    Wc_dot: FloatArray
    ex: FloatArray
    ev: FloatArray


def position_loop(model: VehicleModel, gains: GeometricGains, x: FloatArray, v: FloatArray,
                  R: FloatArray, w: FloatArray, flat: Mapping[str, Any],
                  force_offset: FloatArray) -> PositionCommand:
    """Lee's position loop with the analytic derivatives of the attitude command.

    Parameters
    ----------
    model : VehicleModel
    gains : GeometricGains
    x, v : ndarray, shape (3,)
        Position (m) and velocity (m/s), world frame.
    R : ndarray, shape (3, 3)
        Attitude.
    w : ndarray, shape (3,)
        Body rates, rad/s.
    flat : mapping
        RotorPy flat output (``x`` .. ``x_ddddot``, ``yaw``, ``yaw_dot``, ``yaw_ddot``).
    force_offset : ndarray, shape (3,)
        Estimated external force to cancel (world, N); zero for plain Lee.
    """
    m, g = model.mass, model.g
    xd, vd, ad, jd, sd, yaw, yaw_d, yaw_dd = read_flat(flat)
    ex, ev = x - xd, v - vd
    A = -gains.kx * ex - gains.kv * ev + m * g * E3 + m * ad - force_offset
    b3 = R[:, 2]
    f = float(A @ b3)
    # derivatives from the nominal model (the offset held constant)
    ev_dot = (f * b3 + force_offset) / m - g * E3 - ad
    A_dot = -gains.kx * ev - gains.kv * ev_dot + m * jd
    b3_dot = R @ cross(w, E3)
    f_dot = float(A_dot @ b3 + A @ b3_dot)
    ev_ddot = (f_dot * b3 + f * b3_dot) / m - jd
    A_ddot = -gains.kx * ev_dot - gains.kv * ev_ddot + m * sd
    if float(A @ A) < (1e-6 * m * g) ** 2:
        A = A + 1e-6 * m * g * E3  # free-fall command: keep b3c defined
    b3c, b3c_d, b3c_dd = unit_with_derivatives(A, A_dot, A_ddot)
    c, s = np.cos(yaw), np.sin(yaw)
    b1d = np.array([c, s, 0.0])
    b1d_d = yaw_d * np.array([-s, c, 0.0])
    b1d_dd = yaw_dd * np.array([-s, c, 0.0]) - yaw_d ** 2 * b1d
    C = cross(b3c, b1d)
    if float(C @ C) < 1e-12:  # b3c parallel to b1d: use the current heading
        b1d, b1d_d, b1d_dd = R[:, 0].copy(), np.zeros(3), np.zeros(3)
        C = cross(b3c, b1d)
    C_d = cross(b3c_d, b1d) + cross(b3c, b1d_d)
    C_dd = cross(b3c_dd, b1d) + 2.0 * cross(b3c_d, b1d_d) + cross(b3c, b1d_dd)
    b2c, b2c_d, b2c_dd = unit_with_derivatives(C, C_d, C_dd)
    b1c = cross(b2c, b3c)
    b1c_d = cross(b2c_d, b3c) + cross(b2c, b3c_d)
    b1c_dd = cross(b2c_dd, b3c) + 2.0 * cross(b2c_d, b3c_d) + cross(b2c, b3c_dd)
    Rc = np.column_stack([b1c, b2c, b3c])
    Rc_d = np.column_stack([b1c_d, b2c_d, b3c_d])
    Rc_dd = np.column_stack([b1c_dd, b2c_dd, b3c_dd])
    Wc = vee(Rc.T @ Rc_d)
    Wh = hat(Wc)
    Wc_dot = vee(Rc.T @ Rc_dd - Wh @ Wh)
    return PositionCommand(f, A, Rc, Wc, Wc_dot, ex, ev)


def attitude_terms(R: FloatArray, w: FloatArray, Rc: FloatArray, Wc: FloatArray,
                   Wc_dot: FloatArray) -> tuple[FloatArray, FloatArray, float, FloatArray]:
    """The errors and the feedforward of Lee's attitude law.

    Parameters
    ----------
    R : ndarray, shape (3, 3)
        Attitude.
    w : ndarray, shape (3,)
        Body rates, rad/s.
    Rc : ndarray, shape (3, 3)
        Attitude command.
    Wc, Wc_dot : ndarray, shape (3,)
        Its rates (rad/s) and their derivative (rad/s^2), in the commanded frame.

    Returns
    -------
    eR : ndarray, shape (3,)
    eW : ndarray, shape (3,)
        rad/s.
    psi : float
        ``tr(I - Rc^T R) / 2``.
    acc_ff : ndarray, shape (3,)
        ``-(hat(w) R^T Rc Wc - R^T Rc Wc')``, rad/s^2: the angular acceleration the command
        needs without feedback.
    """
    eR, psi = attitude_error(R, Rc)
    RtRc = R.T @ Rc
    Wd_body = RtRc @ Wc
    eW = w - Wd_body
    acc_ff = RtRc @ Wc_dot - cross(w, Wd_body)
    return eR, eW, psi, acc_ff


class GeometricController:
    """Lee et al. (2010) geometric tracking controller with RotorPy's controller interface.

    Parameters
    ----------
    quad_params : mapping
        The RotorPy vehicle the controller *believes* (it may differ from the flown one).
    gains : GeometricGains, optional
        Default :meth:`GeometricGains.benchmark` for this vehicle.

    Attributes
    ----------
    model : VehicleModel
    gains : GeometricGains
    last : dict
        The last step's internal quantities (errors, ``psi``, the position command).

    Notes
    -----
    :meth:`update` returns the keys of RotorPy's ``SE3Control``; fly it with
    ``control_abstraction='cmd_motor_speeds'`` (its own mixer) or ``'cmd_ctbm'``. Time steps
    come from successive ``t``; call :meth:`reset` between flights.
    """

    def __init__(self, quad_params: Mapping[str, Any], *, gains: GeometricGains | None = None
                 ) -> None:
        self.model = VehicleModel.from_quad_params(quad_params)
        if gains is None:
            gains = GeometricGains.benchmark(self.model)
        if not isinstance(gains, GeometricGains):
            raise TypeError("Parameter gains must be a GeometricGains or None, got "
                            f"{type(gains).__name__}")
        self.gains = gains
        self.reset()

    def reset(self) -> None:
        """Forget the time and every internal state (call between flights)."""
        self._t_prev: float | None = None
        self.last: dict[str, Any] = {}

    def _step_dt(self, t: float) -> float:
        """Time since the previous call, s (0 on the first)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"Parameter t must be finite, got {t!r}")
        dt = 0.0 if self._t_prev is None else max(t - self._t_prev, 0.0)
        self._t_prev = t
        return dt

    def _force_offset(self) -> FloatArray:
        """The estimated external force to cancel, N (world); zero here."""
        return np.zeros(3)

    def _moment_offset(self) -> FloatArray:
        """The estimated external moment to cancel, N m (body); zero here."""
        return np.zeros(3)

    def _augment(self, dt: float, f: float, M: FloatArray, v: FloatArray, R: FloatArray,
                 w: FloatArray, pos: PositionCommand, eR: FloatArray, eW: FloatArray
                 ) -> tuple[float, FloatArray]:
        """Subclass hook: update internal states and return the final ``(f, M)``."""
        return f, M

    def attitude_update(self, t: float, state: Mapping[str, Any], R_d: Any, thrust: float, *,
                        W_d: Any = None, W_d_dot: Any = None) -> dict[str, Any]:
        """Lee's attitude-controlled flight mode: track ``R_d`` at a given thrust.

        The position loop's thrust ``f = A . R e3`` is <= 0 past 90 degrees of tilt, where the
        rotors cannot push; Lee's almost-global attitude result is for this mode.

        Parameters
        ----------
        t : float
            s.
        state : mapping
            RotorPy state (``x, v, q, w``).
        R_d : array_like, shape (3, 3)
            Desired attitude.
        thrust : float
            Collective thrust to hold, N.
        W_d, W_d_dot : array_like, shape (3,), optional
            Desired rates (rad/s) and their derivative (rad/s^2), desired frame; default 0.
        """
        self._step_dt(t)
        _, _, R, w = read_state(state)
        R_d = np.asarray(R_d, dtype=float)
        if R_d.shape != (3, 3):
            raise ValueError(f"Parameter R_d has shape {R_d.shape} but should be (3, 3)")
        W_d = np.zeros(3) if W_d is None else as_vec3(W_d, "W_d")
        W_d_dot = np.zeros(3) if W_d_dot is None else as_vec3(W_d_dot, "W_d_dot")
        eR, eW, psi, acc_ff = attitude_terms(R, w, R_d, W_d, W_d_dot)
        J = self.model.inertia
        M = -self.gains.kR * eR - self.gains.kW * eW + cross(w, J @ w) + J @ acc_ff
        self.last = {"eR": eR, "eW": eW, "psi": psi}
        return command_dict(self.model, float(thrust), M, R_d, W_d, np.zeros(3), np.zeros(3))

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any]
               ) -> dict[str, Any]:
        """RotorPy's controller interface: the command for time ``t`` (s).

        Parameters
        ----------
        t : float
            s.
        state : mapping
            ``x`` (m), ``v`` (m/s), ``q`` ``[i, j, k, w]``, ``w`` (rad/s), world z up.
        flat_output : mapping
            The reference of a RotorPy trajectory.

        Returns
        -------
        dict
            See :func:`~lagmpc_quadrotor.rotorpy.baselines._common.command_dict`.
        """
        dt = self._step_dt(t)
        x, v, R, w = read_state(state)
        pos = position_loop(self.model, self.gains, x, v, R, w, flat_output,
                            self._force_offset())
        eR, eW, psi, acc_ff = attitude_terms(R, w, pos.Rc, pos.Wc, pos.Wc_dot)
        J = self.model.inertia
        M = (-self.gains.kR * eR - self.gains.kW * eW + cross(w, J @ w) + J @ acc_ff
             - self._moment_offset())
        self.last = {"eR": eR, "eW": eW, "psi": psi, "position": pos}
        f, M = self._augment(dt, pos.f, M, v, R, w, pos, eR, eW)
        return command_dict(self.model, f, M, pos.Rc, pos.Wc, np.asarray(flat_output["x_dot"]),
                            pos.A / self.model.mass)

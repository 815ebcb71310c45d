"""RotorPy trajectory, controller and plant adapters around lagmpc objects."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray, as_float_array

from ..trajectories import Trajectory
from ..vehicle.params import QuadrotorParams
from ._frames import (
    _M,
    RPM_TO_RAD_S,
    _check_params,
    _require_rotorpy,
    state_from_rotorpy,
    state_to_rotorpy,
    wrench_to_rotorpy,
)
from ._params import RotorPyAero, quad_params_from


def _as_reference(reference: Any) -> Callable[[FloatArray], FloatArray]:
    if isinstance(reference, Trajectory):
        return reference.outputs
    if callable(reference):
        return reference
    raise TypeError("Parameter reference must be a lagmpc Trajectory or a callable "
                    "reference(t) -> (K, q)")


class RotorPyTrajectory:
    """A lagmpc :class:`~lagmpc_quadrotor.trajectories.Trajectory` as a RotorPy trajectory.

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
    telemetry : RotorTelemetry, optional
        Told ``state['rotor_speeds']`` before every step (the lag states of an
        actuator-aware design whose state provider reads it).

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
                 rotor_order: Any = None, telemetry: Any = None) -> None:
        order = (0, 1, 2, 3) if rotor_order is None else tuple(int(i) for i in rotor_order)
        if sorted(order) != [0, 1, 2, 3]:
            raise ValueError(f"Parameter rotor_order must be a permutation of 0..3, got {order}")
        self._order = list(order)
        if thrust not in ("deviation", "total"):
            raise ValueError(f"Parameter thrust must be 'deviation' or 'total', got {thrust!r}")
        self.thrust = thrust
        if telemetry is not None and not callable(getattr(telemetry, "read", None)):
            raise TypeError("Parameter telemetry must have read(rotor_speeds) (RotorTelemetry)")
        self.telemetry = telemetry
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
        if self.telemetry is not None:
            self.telemetry.read(state["rotor_speeds"])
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
        object (``update(t, position) -> (3,)`` in RotorPy's world, e.g.
        :class:`ScenarioWindProfile` for our mean wind + Dryden gusts). Only acts with
        ``aero``. A profile with ``reset()`` is reset by :meth:`reset`.
    hover_thrust : float, optional
        The thrust ``u_1`` is a deviation from, N: ``T = u_1 + hover_thrust``. Default: this
        vehicle's weight. Give the *design* model's weight when the flown vehicle's mass is
        mismatched (as :class:`~lagmpc_quadrotor.vehicle.dynamics.QuadrotorPlant` does), so that the
        controller meets the mismatch instead of having it compensated here.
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
        ``[T - hover_thrust, tau]`` of the clipped rotor commands (N, N m).
    vehicle : rotorpy.vehicles.multirotor.Multirotor
    """

    n_states = 12
    n_inputs = 4

    def __init__(self, params: QuadrotorParams, dt: float, *, x0: Any = None,
                 aero: RotorPyAero | None = None, wind: Any = None,
                 hover_thrust: float | None = None, steps_per_sample: int = 1,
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
        ht = params.weight if hover_thrust is None else float(hover_thrust)
        if not (math.isfinite(ht) and ht > 0):
            raise ValueError(f"Parameter hover_thrust must be a positive number (N), got "
                             f"{hover_thrust!r}")
        self.hover_thrust = ht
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
        if callable(getattr(self.wind_profile, "reset", None)):
            self.wind_profile.reset()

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

    @property
    def actuator_wrench(self) -> FloatArray:
        """``[T - hover_thrust, tau_phi, tau_theta, tau_psi]`` the rotors produce now (N, N m),
        shape (4,): the mixer on RotorPy's current (lagging) rotor speeds, as
        :attr:`lagmpc_quadrotor.vehicle.dynamics.QuadrotorPlant.actuator_wrench` (the lag states
        of an actuator-aware design, read as ESC telemetry)."""
        w = self.rotor_speeds
        out = self._mix @ (w * w)
        out[0] -= self.hover_thrust
        return out

    @property
    def wind_velocity(self) -> FloatArray:
        """The wind velocity of the last RotorPy step in our NED world, m/s, shape (3,)."""
        return _M * np.asarray(self._rp["wind"], dtype=float)

    def step(self, u: Any) -> FloatArray:
        """Apply ``u = [T - hover_thrust, tau_phi, tau_theta, tau_psi]`` for one period;
        return ``X``."""
        u = np.asarray(u, dtype=float)
        if u.shape != (4,):
            raise ValueError(f"Parameter u has shape {u.shape} but should be (4,)")
        if not np.isfinite(u).all():
            raise ValueError(f"Parameter u must be finite, got {u}")
        _, moment = wrench_to_rotorpy(u, self.params)
        thrust = float(u[0] + self.hover_thrust)
        control = {"cmd_thrust": thrust, "cmd_moment": moment}
        cmd = self.vehicle.get_cmd_motor_speeds(self._rp, control) / RPM_TO_RAD_S
        w2 = np.sign(cmd) * cmd**2
        w2c = np.clip(w2, 0.0, self._w2_max)
        if np.any(w2c != w2):
            self.saturated_steps += 1
        applied = self._mix @ w2c
        applied[0] -= self.hover_thrust
        self.last_applied = applied
        h = self.dt / self.steps_per_sample
        for _ in range(self.steps_per_sample):
            if self.wind_profile is not None:
                self._rp["wind"] = np.asarray(self.wind_profile.update(self.t, self._rp["x"]),
                                              dtype=float)
            self._rp = self.vehicle.step(self._rp, control, h)
            self.t += h
        return self.state


# ---------------------------------------------------------------------------- wind
class ScenarioWindProfile:
    """Our wind (a :class:`~lagmpc_quadrotor.vehicle.wind.WindField`: mean wind + Dryden gusts) as a
    RotorPy wind profile, so that our plant and RotorPy see the *same* gust realisation.

    ``update(t, position)`` returns, in RotorPy's z-up world (``M`` times ours), the wind of
    control period ``k = floor(t / dt)``: sample ``k`` of the field, drawn in order and cached,
    so that any number of calls within a period (RotorPy steps, ``steps_per_sample``) see the
    same value. Our :class:`~lagmpc_quadrotor.vehicle.dynamics.QuadrotorPlant` calls the field once
    per period at its start, i.e. also uses sample ``k`` over period ``k``: with the same seed
    the two plants are driven by identical wind velocities.

    Parameters
    ----------
    field : callable
        ``field(t) -> (3,)`` NED wind, m/s, advancing one sample per call (a
        :class:`~lagmpc_quadrotor.vehicle.wind.WindField`); ``reset()`` is forwarded when it
        has one.
    dt : float
        The control period, s (the field's sampling period).
    """

    def __init__(self, field: Callable[[float], Any], dt: float) -> None:
        if not callable(field):
            raise TypeError("Parameter field must be a callable field(t) -> (3,) (m/s, NED)")
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"Parameter dt must be a positive number (s), got {dt!r}")
        self.field = field
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        """Restart the field (its gusts from their seed) and forget the cached samples."""
        reset = getattr(self.field, "reset", None)
        if callable(reset):
            reset()
        self._samples: list[FloatArray] = []

    def ned(self, t: float) -> FloatArray:
        """The wind at time ``t`` in our NED world, m/s, shape (3,)."""
        k = max(0, math.floor(float(t) / self.dt + 1e-6))
        while len(self._samples) <= k:
            v = as_float_array("wind", self.field(len(self._samples) * self.dt), shape=(3,))
            self._samples.append(v)
        return self._samples[k].copy()

    def update(self, t: float, position: Any = None) -> FloatArray:
        """RotorPy's wind-profile interface: the wind at ``t`` (s), RotorPy world, m/s."""
        return _M * self.ned(t)

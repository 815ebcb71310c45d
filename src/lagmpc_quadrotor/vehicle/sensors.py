"""Quadrotor measurements and the state the controller is given (true, or estimated).

Measurement ``y = [x, y, z, phi, theta, psi, phid, thetad, psid] + noise`` (9 channels):

* position (motion capture / GNSS-like), white noise ``sigma_p`` (m) per axis;
* attitude (IMU attitude fusion), white noise ``sigma_att`` (rad) per angle;
* Euler-angle rates from the gyro (body rates mapped through ``J^-1``; the noise and an
  optional constant bias are modelled directly on the Euler rates, a small-angle
  simplification), white noise ``sigma_rate`` (rad/s) plus ``bias`` (rad/s).

:class:`QuadrotorStateProvider` gives the controller either the true state (the paper's
assumption) or a Kalman estimate on the controller's design model from these measurements.
Lag states of an actuator-aware design come from the plant's rotor speeds
(:attr:`~lagmpc_quadrotor.vehicle.dynamics.QuadrotorPlant.actuator_wrench`, i.e. ESC telemetry) when
there is no estimator, and from the filter otherwise; delay states are the controller's own
past commands in both cases.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lagmpc.actuators import ActuatorLayout
from lagmpc.estimation import KalmanFilter, StateAssembly
from lagmpc.validation import FloatArray, as_float_array

__all__ = ["MEASURED", "Measurement", "QuadrotorSensors", "QuadrotorStateProvider"]

MEASURED = (0, 1, 2, 6, 7, 8, 9, 10, 11)
"""State indices the sensors measure: position, attitude, Euler-angle rates."""


class Measurement:
    """Named slices of the measurement vector ``y`` (use these instead of numbers)."""

    POSITION = slice(0, 3)
    """``[x, y, z]``, m."""
    ATTITUDE = slice(3, 6)
    """``[phi, theta, psi]``, rad."""
    EULER_RATES = slice(6, 9)
    """``[phid, thetad, psid]`` from the gyro, rad/s (biased)."""
    N = 9


class QuadrotorSensors:
    """Noisy measurements of position, attitude and Euler-angle rates (seeded).

    Parameters
    ----------
    position_sigma : float
        m.
    attitude_sigma : float
        rad.
    rate_sigma : float
        rad/s.
    rate_bias : array_like, shape (3,)
        Constant rate bias, rad/s.
    seed : int
    """

    def __init__(self, position_sigma: float, attitude_sigma: float, rate_sigma: float,
                 rate_bias: Any = (0.0, 0.0, 0.0), seed: int = 0) -> None:
        s = np.array([position_sigma] * 3 + [attitude_sigma] * 3 + [rate_sigma] * 3, float)
        if not np.isfinite(s).all() or (s < 0).any():
            raise ValueError(f"Parameter sigmas must be finite and >= 0, got {s}")
        self.sigma = s
        self.bias = np.concatenate([np.zeros(6),
                                    as_float_array("rate_bias", rate_bias, shape=(3,))])
        self.seed = int(seed)
        self.H = np.eye(12)[list(MEASURED)]
        self.reset()

    def reset(self) -> None:
        """Restart the noise generator from its seed."""
        self._rng = np.random.default_rng(self.seed)

    def measure(self, X: FloatArray) -> FloatArray:
        """``y`` for the true state ``X`` (shape (12,)), shape (9,)."""
        return self.H @ X + self.bias + self.sigma * self._rng.standard_normal(Measurement.N)


class QuadrotorStateProvider:
    """The controller's state: true or estimated plant state, lag and delay states.

    Parameters
    ----------
    layout : ActuatorLayout
        The design model's layout (plant part = the 12 paper states).
    plant : QuadrotorPlant, optional
        Read for the lag states when there is no estimator.
    sensors : QuadrotorSensors, optional
        With ``observer``: the measurement source.
    observer : KalmanFilter, optional
        On the design model (possibly with disturbance states after the design states);
        its first ``layout.n_states`` states are handed to the controller.
    lag_from_plant : bool
        With an observer: still read the lag states from the plant's rotor speeds (ESC
        telemetry) instead of the filter's estimate.
    """

    def __init__(self, layout: ActuatorLayout, plant: Any = None,
                 sensors: QuadrotorSensors | None = None,
                 observer: KalmanFilter | None = None, lag_from_plant: bool = False) -> None:
        if (sensors is None) != (observer is None):
            raise ValueError("Parameters sensors and observer go together")
        if observer is None and layout.lagged and plant is None:
            raise ValueError("Parameter plant is needed for the lag states without an observer")
        self.layout = layout
        self.plant = plant
        self.sensors = sensors
        self.observer = observer
        self.lag_from_plant = bool(lag_from_plant)
        self.assembly = StateAssembly(
            layout, observer=observer,
            lag_source="telemetry" if observer is None or lag_from_plant else "estimate")
        self.reset()

    def reset(self) -> None:
        """Forget the past commands, restart noise and filter."""
        if self.sensors is not None:
            self.sensors.reset()
        self.assembly.reset()

    @property
    def estimate(self) -> FloatArray | None:
        """The filter's last estimate (``None`` without one, or before the first sample)."""
        return self.assembly.estimate

    def measure(self, x_true: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """What the flight computer receives: the measurement (the true 12-state without
        sensors) and the delivered lagged inputs from rotor-speed telemetry (or ``None``)."""
        y = (self.sensors.measure(x_true) if self.sensors is not None
             else np.asarray(x_true, dtype=float))
        tel = self._plant_lag() if self.assembly.telemetry_used else None
        return y, tel

    def state(self, x_true: FloatArray) -> FloatArray:
        """The controller's state for the plant's true 12-state ``x_true``."""
        return self.assembly.state(*self.measure(x_true))

    def _plant_lag(self) -> FloatArray:
        # plants without rotor states (no lag): the delivered input is the last one
        w = getattr(self.plant, "actuator_wrench", None)
        return (w if w is not None else self.plant.last_applied)[list(self.layout.lagged)]

    def record(self, u: FloatArray) -> None:
        """Remember the command (it enters the delay line)."""
        self.assembly.record(u)

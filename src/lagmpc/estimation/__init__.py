"""State estimation for any :class:`~lagmpc.model.DiscreteModel`: Kalman filters (steady-state
and time-varying) and constant-disturbance augmentation for offset-free estimation."""

from .kalman import KalmanFilter, Observer, steady_state_kalman, with_disturbances

__all__ = ["KalmanFilter", "Observer", "steady_state_kalman", "with_disturbances"]

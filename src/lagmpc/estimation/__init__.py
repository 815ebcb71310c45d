"""State estimation for any :class:`~lagmpc.model.DiscreteModel`: Kalman filters (steady-state
and time-varying), constant-disturbance augmentation for offset-free estimation, and the
assembly of an actuator-aware design's state from measurements and telemetry."""

from .assembly import LAG_SOURCES, StateAssembly
from .kalman import KalmanFilter, Observer, steady_state_kalman, with_disturbances

__all__ = ["LAG_SOURCES", "KalmanFilter", "Observer", "StateAssembly", "steady_state_kalman",
           "with_disturbances"]

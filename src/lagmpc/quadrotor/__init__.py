"""The quadrotor application of the seed paper (Sharma et al., AIR 2021).

NED world / FRD body frame (z down) throughout, as in the paper.
"""

from .dynamics import QuadrotorPlant, state_derivative
from .limits import InputLimitPolicy, input_bounds, torque_limits
from .linearize import (
    OUTPUT_INDEX,
    STATE_NAMES,
    State,
    discrete_hover_model,
    hover_linearization,
)
from .params import QuadrotorParams

__all__ = [
    "OUTPUT_INDEX",
    "STATE_NAMES",
    "InputLimitPolicy",
    "QuadrotorParams",
    "QuadrotorPlant",
    "State",
    "discrete_hover_model",
    "hover_linearization",
    "input_bounds",
    "state_derivative",
    "torque_limits",
]

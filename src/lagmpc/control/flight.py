"""The whole controller of one sample: measurement in, actuator command out.

:class:`FlightController` is what runs on a vehicle each sample: the state assembly
(:class:`~lagmpc.estimation.assembly.StateAssembly`: a Kalman filter with disturbance states or
full-state feedback, the lag states from telemetry or the filter, the delay line of past
commands), the MPC step of a controller designed on the actuator-aware model, and an optional
:class:`OutputMap` from the controller's inputs to actuator commands (a vehicle's mixer).
:func:`lagmpc.codegen.generate_flight` writes the same sample as C (``<prefix>_control``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..actuators import ActuatorLayout
from ..estimation.assembly import StateAssembly
from ..estimation.kalman import KalmanFilter
from ..validation import FloatArray, as_float_array
from .types import StepResult

__all__ = ["FlightController", "FlightStep", "OutputMap"]


@dataclass(frozen=True, eq=False)
class OutputMap:
    """``v = f(clip(matrix @ u + offset, lower, upper))``: controller inputs to actuator
    commands, with ``f`` the element-wise square root when ``sqrt`` (e.g. rotor speeds from
    squared speeds that are linear in thrust and torques) or the identity.

    Parameters
    ----------
    matrix : array_like, shape (k, m)
    offset : array_like, shape (k,)
    lower, upper : array_like, shape (k,)
        Bounds of the pre-image (``lower >= 0`` with ``sqrt``).
    sqrt : bool
    """

    matrix: Any
    offset: Any
    lower: Any
    upper: Any
    sqrt: bool = False

    def __post_init__(self) -> None:
        M = as_float_array("matrix", self.matrix, ndim=2)
        k = M.shape[0]
        for name in ("offset", "lower", "upper"):
            object.__setattr__(self, name, as_float_array(name, getattr(self, name),
                                                          shape=(k,), allow_inf=True))
        object.__setattr__(self, "matrix", M)
        if (self.lower > self.upper).any():
            raise ValueError("Parameter lower must not exceed upper")
        if self.sqrt and (self.lower < 0).any():
            raise ValueError("Parameter lower must be >= 0 with sqrt")

    @property
    def n_outputs(self) -> int:
        """``k``."""
        return int(self.matrix.shape[0])

    def apply(self, u: Any) -> FloatArray:
        """The actuator commands of ``u`` (shape (m,)), shape (k,)."""
        v = np.clip(self.matrix @ np.asarray(u, dtype=float) + self.offset, self.lower,
                    self.upper)
        return np.sqrt(v) if self.sqrt else v


class FlightStep(NamedTuple):
    """One sample of a :class:`FlightController`.

    Attributes
    ----------
    result : StepResult
        The MPC step (``result.u`` the input, in the design model's units).
    commands : ndarray, shape (k,), or None
        The actuator commands (the :class:`OutputMap` of ``result.u``), ``None`` without one.
    state : ndarray, shape (n,)
        The design model's state the step was given.
    """

    result: StepResult
    commands: FloatArray | None
    state: FloatArray


class FlightController:
    """State assembly, MPC step and output map of one sample.

    Parameters
    ----------
    controller : LaguerreMPC, CompiledMPC or CController
        Designed on the model that ``layout`` describes (``controller.plant.n_states ==
        layout.n_states``).
    layout : ActuatorLayout
    observer : KalmanFilter, optional
        The filter on the design model (see :class:`~lagmpc.estimation.assembly.StateAssembly`).
    lag_source : {"telemetry", "estimate"}
    output_map : OutputMap, optional

    Notes
    -----
    It is also a :class:`~lagmpc.sim.protocols.Controller`-like object for loops that give it
    measurements: :meth:`control` takes ``y``, ``telemetry`` and ``r``.
    """

    def __init__(self, controller: Any, layout: ActuatorLayout, *,
                 observer: KalmanFilter | None = None, lag_source: str = "telemetry",
                 output_map: OutputMap | None = None) -> None:
        plant = getattr(controller, "plant", None)
        if plant is None or not hasattr(controller, "step"):
            raise TypeError(f"Parameter controller must be a controller with step() and plant, "
                            f"got {type(controller).__name__}")
        if plant.n_states != layout.n_states:
            raise ValueError(f"Parameter layout has {layout.n_states} states; the controller's "
                             f"model has {plant.n_states}")
        if output_map is not None:
            if not isinstance(output_map, OutputMap):
                raise TypeError("Parameter output_map must be an OutputMap")
            if output_map.matrix.shape[1] != plant.n_inputs:
                raise ValueError(f"Parameter output_map has {output_map.matrix.shape[1]} "
                                 f"columns; the controller has {plant.n_inputs} inputs")
        self.controller = controller
        self.assembly = StateAssembly(layout, observer=observer, lag_source=lag_source)
        self.output_map = output_map

    @property
    def plant(self) -> Any:
        """The controller's design model."""
        return self.controller.plant

    @property
    def preview(self) -> bool:
        """The controller's reference mode."""
        return bool(getattr(self.controller, "preview", False))

    @property
    def Np(self) -> int:
        """The controller's horizon."""
        return int(self.controller.Np)

    @property
    def u_prev(self) -> FloatArray:
        """The last input."""
        return np.asarray(self.controller.u_prev, dtype=float)

    def reset(self) -> None:
        """Reset the controller, the filter and the delay line."""
        self.controller.reset()
        self.assembly.reset()

    def control(self, y: Any, telemetry: Any, r: Any) -> FlightStep:
        """One sample: measurement ``y``, delivered lagged inputs ``telemetry`` (or ``None``)
        and the reference ``r`` (``(q,)``, or ``(Np, q)`` in preview mode)."""
        xc = self.assembly.state(y, telemetry)
        res = self.controller.step(xc, r)
        self.assembly.record(res.u)
        v = None if self.output_map is None else self.output_map.apply(res.u)
        return FlightStep(res, v, xc)

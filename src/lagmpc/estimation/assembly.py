"""The controller's state, assembled each sample from what is measured.

An actuator-aware design (:func:`lagmpc.actuators.with_actuators`) has the state
``[x (n_plant); z (lag states); u(k-1) .. u(k-d) (delay line)]``. At each sample
:class:`StateAssembly` gives it

* the plant part: the measurement itself (full-state feedback), or the estimate of a Kalman
  filter on the design model (possibly with disturbance states after the design states),
  updated from the measurement and the last command;
* the lag states: the delivered actuator values (``telemetry``, e.g. thrusts from rotor-speed
  telemetry) or, with a filter, its estimate;
* the delay line: the controller's own past commands (known exactly: never estimated).

:class:`~lagmpc.control.flight.FlightController` runs it before the MPC step; the C generator
(:mod:`lagmpc.codegen.flight`) writes the same computation in C.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from ..actuators import ActuatorLayout
from ..validation import FloatArray, as_float_array
from .kalman import KalmanFilter

__all__ = ["LAG_SOURCES", "StateAssembly"]

LAG_SOURCES = ("telemetry", "estimate")
"""Where the lag states come from: the delivered actuator values, or the filter's estimate."""


class StateAssembly:
    """The design model's state from a measurement, telemetry and the past commands.

    Parameters
    ----------
    layout : ActuatorLayout
        The design model's layout.
    observer : KalmanFilter, optional
        On the design model, its first ``layout.n_states`` states being the design's; the
        measurement ``y`` is then the filter's (``observer.H`` rows). Without it ``y`` is the
        plant state itself, shape (``layout.n_plant``,).
    lag_source : {"telemetry", "estimate"}
        Where the lag states come from (``"estimate"`` needs an observer). Ignored when the
        design has no lag states.

    Examples
    --------
    >>> from lagmpc import DiscreteModel
    >>> from lagmpc.actuators import actuator_layout
    >>> m = DiscreteModel.from_continuous([[0.0]], [[1.0]], [[1.0]], dt=0.1)
    >>> a = StateAssembly(actuator_layout(m, 0.05, 1))
    >>> a.state([2.0], telemetry=[0.5]).tolist()
    [2.0, 0.5, 0.0]
    >>> a.record([1.0]); a.state([2.1], telemetry=[0.6]).tolist()
    [2.1, 0.6, 1.0]
    """

    def __init__(self, layout: ActuatorLayout, *, observer: KalmanFilter | None = None,
                 lag_source: str = "telemetry") -> None:
        if not isinstance(layout, ActuatorLayout):
            raise TypeError(f"Parameter layout must be an ActuatorLayout, got "
                            f"{type(layout).__name__}")
        if observer is not None and not isinstance(observer, KalmanFilter):
            raise TypeError(f"Parameter observer must be a KalmanFilter, got "
                            f"{type(observer).__name__}")
        if lag_source not in LAG_SOURCES:
            raise ValueError(f"Parameter lag_source must be one of {LAG_SOURCES}, got "
                             f"{lag_source!r}")
        if lag_source == "estimate" and observer is None and layout.lagged:
            raise ValueError("Parameter lag_source = 'estimate' needs an observer")
        if observer is not None and observer.model.n_states < layout.n_states:
            raise ValueError(f"Parameter observer has {observer.model.n_states} states; the "
                             f"design has {layout.n_states}")
        self.layout = layout
        self.observer = observer
        self.lag_source = lag_source
        self.reset()

    @property
    def n_measurements(self) -> int:
        """Length of ``y``."""
        return (self.layout.n_plant if self.observer is None
                else int(self.observer.H.shape[0]))

    @property
    def telemetry_used(self) -> bool:
        """Whether :meth:`state` reads ``telemetry`` (lag states from the delivered values)."""
        return bool(self.layout.lagged) and (self.observer is None
                                             or self.lag_source == "telemetry")

    def reset(self) -> None:
        """Forget the past commands and restart the filter."""
        d, m = self.layout.delay_steps, self.layout.n_inputs
        self._past: deque[FloatArray] = deque([np.zeros(m) for _ in range(d)], maxlen=d)
        self._u_last = np.zeros(m)
        if self.observer is not None:
            self.observer.reset()
        self.estimate: FloatArray | None = None

    def state(self, y: Any, telemetry: Any = None) -> FloatArray:
        """The design model's state at this sample.

        Parameters
        ----------
        y : array_like, shape (n_measurements,)
            The measurement (the plant state without an observer).
        telemetry : array_like, shape (len(layout.lagged),), optional
            Delivered values of the lagged inputs now (needed when :attr:`telemetry_used`).
        """
        lay = self.layout
        y = as_float_array("y", y, shape=(self.n_measurements,))
        tel = None
        if self.telemetry_used:
            if telemetry is None:
                raise ValueError("Parameter telemetry is needed: the lag states come from "
                                 "the delivered actuator values")
            tel = as_float_array("telemetry", telemetry, shape=(len(lay.lagged),))
        if self.observer is not None:
            xh = self.observer.update(y, self._u_last)
            self.estimate = xh
            xc = xh[:lay.n_states].copy()
            if lay.delay_steps:  # the delay line holds known commands: no need to estimate
                xc[lay.delay_slice] = np.concatenate(list(self._past))
            if tel is not None:
                xc[lay.lag_slice] = tel
            return xc
        lag = tel if tel is not None else np.zeros(0)
        past = np.array(list(self._past)).reshape(lay.delay_steps, lay.n_inputs)
        return lay.state(y, lag, past)

    def record(self, u: Any) -> None:
        """The command just computed: it enters the delay line and the next filter update."""
        u = np.asarray(u, dtype=float).copy()
        self._u_last = u
        if self.layout.delay_steps:
            self._past.appendleft(u)

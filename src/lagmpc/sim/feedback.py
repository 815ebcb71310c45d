"""Loop plumbing for realistic runs: a computation delay on the plant side and a controller
whose state comes from an estimator (or any other map) instead of the true plant state.

:func:`lagmpc.sim.simulate.simulate` hands the controller the plant's true state; wrapping
the controller in :class:`MappedStateController` makes that the *input* of a
:class:`StateProvider` (which may add sensor noise and run an observer, or append actuator
and delay states) and gives the controller what the provider returns. The metrics still use
the true state.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..model import DiscreteModel
from ..validation import FloatArray, as_int

__all__ = ["DelayedPlant", "MappedStateController", "MeasuredController", "MeasurementSource",
           "StateProvider"]


class DelayedPlant:
    """A plant that applies each command ``d`` samples late (a computation delay).

    The command given at sample ``k`` is applied over ``[t_{k+d}, t_{k+d+1})``; before that the
    plant receives ``u0`` (default 0, i.e. hover for the quadrotor's deviation inputs).

    Parameters
    ----------
    plant : Plant
        Any plant with ``dt``, ``state``, ``reset`` and ``step``.
    delay_steps : int
        ``d >= 0``.
    u0 : array_like, shape (n_u,), optional
        What is in flight at the start.
    """

    def __init__(self, plant: Any, delay_steps: int, u0: Any = None) -> None:
        self.inner = plant
        self.delay_steps = as_int("delay_steps", delay_steps, minimum=0)
        self.dt = plant.dt
        self._u0 = None if u0 is None else np.asarray(u0, dtype=float).copy()
        self._queue: deque[FloatArray] = deque()

    def reset(self, x0: FloatArray | None = None) -> None:
        """Reset the inner plant and empty the delay line."""
        self.inner.reset(x0)
        self._queue.clear()

    @property
    def state(self) -> FloatArray:
        """The inner plant's state."""
        return self.inner.state

    @property
    def last_applied(self) -> FloatArray:
        """What the inner plant realised in the last period."""
        return self.inner.last_applied

    @property
    def saturated_steps(self) -> int:
        """The inner plant's saturation count."""
        return int(getattr(self.inner, "saturated_steps", 0))

    def step(self, u: FloatArray) -> FloatArray:
        """Queue ``u``; apply the command of ``d`` samples ago."""
        u = np.asarray(u, dtype=float).copy()
        if not self._queue and self.delay_steps:
            fill = np.zeros_like(u) if self._u0 is None else self._u0
            self._queue.extend(fill.copy() for _ in range(self.delay_steps))
        self._queue.append(u)
        return self.inner.step(self._queue.popleft())

    def __getattr__(self, name: str) -> Any:  # params, rotor_speeds, ... of the inner plant
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)


@runtime_checkable
class StateProvider(Protocol):
    """Turns the true plant state into the state a controller is given."""

    def reset(self) -> None: ...

    def state(self, x_true: FloatArray) -> FloatArray:
        """The controller's state at this sample (may measure, add noise, estimate)."""
        ...

    def record(self, u: FloatArray) -> None:
        """Told the command just computed (applied from now on, or ``d`` samples later)."""
        ...


class MappedStateController:
    """A controller fed by a :class:`StateProvider`.

    Parameters
    ----------
    controller : LaguerreMPC or compatible
        Designed on its own model (e.g. with actuator and delay states).
    output_model : DiscreteModel
        Model of the *true* plant state, used by :func:`~lagmpc.sim.simulate.simulate` for
        ``dt``, ``C`` (outputs of the true state) and ``n_inputs``.
    provider : StateProvider
    """

    def __init__(self, controller: Any, output_model: DiscreteModel,
                 provider: StateProvider) -> None:
        if not isinstance(output_model, DiscreteModel):
            raise TypeError("Parameter output_model must be a DiscreteModel")
        if not isinstance(provider, StateProvider):
            raise TypeError("Parameter provider must implement StateProvider")
        self.controller = controller
        self.plant = output_model
        self.provider = provider
        self.last_state: FloatArray | None = None

    @property
    def Np(self) -> int:
        """The controller's horizon."""
        return int(self.controller.Np)

    @property
    def preview(self) -> bool:
        """The controller's reference mode."""
        return bool(getattr(self.controller, "preview", False))

    @property
    def u_prev(self) -> FloatArray:
        """The controller's last input."""
        return self.controller.u_prev

    def reset(self, **kwargs: Any) -> None:
        """Reset the controller and the provider."""
        self.controller.reset(**kwargs)
        self.provider.reset()

    def step(self, x: Any, r: Any) -> Any:
        """Map the true state, step the controller, tell the provider the command."""
        xc = self.provider.state(np.asarray(x, dtype=float))
        self.last_state = xc
        res = self.controller.step(xc, r)
        self.provider.record(res.u)
        return res


class MeasurementSource(Protocol):
    """What a flight computer receives from the plant: ``measure(x_true) -> (y, telemetry)``."""

    def reset(self) -> None: ...

    def measure(self, x_true: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """The measurement and the delivered lagged inputs (or ``None``) at this sample."""
        ...


class MeasuredController:
    """A whole flight controller (``control(y, telemetry, r)``, e.g.
    :class:`~lagmpc.control.flight.FlightController` or its generated C) fed by a
    :class:`MeasurementSource`, as a :class:`~lagmpc.sim.protocols.Controller`.

    Parameters
    ----------
    flight : FlightController or CFlightController
    output_model : DiscreteModel
        Model of the *true* plant state (``dt``, ``C``, ``n_inputs`` for
        :func:`~lagmpc.sim.simulate.simulate`).
    source : MeasurementSource
    """

    def __init__(self, flight: Any, output_model: DiscreteModel,
                 source: MeasurementSource) -> None:
        if not isinstance(output_model, DiscreteModel):
            raise TypeError("Parameter output_model must be a DiscreteModel")
        if not hasattr(flight, "control"):
            raise TypeError(f"Parameter flight must have control(y, telemetry, r), got "
                            f"{type(flight).__name__}")
        self.flight = flight
        self.plant = output_model
        self.source = source

    @property
    def Np(self) -> int:
        """The controller's horizon."""
        return int(self.flight.Np)

    @property
    def preview(self) -> bool:
        """The controller's reference mode."""
        return bool(self.flight.preview)

    @property
    def u_prev(self) -> FloatArray:
        """The controller's last input."""
        return np.asarray(self.flight.u_prev, dtype=float)

    def reset(self, **kwargs: Any) -> None:
        """Reset the flight controller and the measurement source."""
        if kwargs:
            raise TypeError(f"reset() of a flight controller takes no options, got "
                            f"{sorted(kwargs)}")
        self.flight.reset()
        self.source.reset()

    def step(self, x: Any, r: Any) -> Any:
        """Measure, then one sample of the flight controller; its step result."""
        y, tel = self.source.measure(np.asarray(x, dtype=float))
        out = self.flight.control(y, tel, r)
        return out[0]

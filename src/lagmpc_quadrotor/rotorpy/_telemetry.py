"""Rotor-speed telemetry: the wrench the rotors deliver, read from RotorPy's rotor speeds."""

from __future__ import annotations

from typing import Any

import numpy as np

from lagmpc.validation import FloatArray, as_float_array

from ..vehicle.params import QuadrotorParams
from ._frames import RPM_TO_RAD_S, _check_params

__all__ = ["RotorTelemetry"]


class RotorTelemetry:
    """What an actuator-aware design reads as its lag states: the delivered
    ``[T - hover_thrust, tau_phi, tau_theta, tau_psi]`` (N, N m, our FRD body frame), from the
    rotor speeds RotorPy reports (ESC telemetry), through our mixer.

    Give it to :class:`~lagmpc_quadrotor.rotorpy.LagMPCController` (``telemetry=``), which
    calls :meth:`read` with ``state['rotor_speeds']`` before every step, and to the design's
    :class:`~lagmpc_quadrotor.vehicle.sensors.QuadrotorStateProvider` as its ``plant``
    (it reads :attr:`actuator_wrench`), as
    :class:`~lagmpc_quadrotor.rotorpy.RotorPyPlant` serves our own harness.

    Parameters
    ----------
    params : QuadrotorParams
        The vehicle the design believes (its mixer).
    hover_thrust : float, optional
        The thrust ``u_1`` is a deviation from, N (default ``params.weight``).
    rotor_order : sequence of 4 int, optional
        RotorPy's index of each of our rotors (:func:`~lagmpc_quadrotor.rotorpy.rotor_order`;
        default ours).

    Notes
    -----
    With the rotors stopped (a start from rest) the thrust reads ``-hover_thrust``: the lag
    states say that no thrust is delivered yet while the controller's memory ``u(k-1) = 0``
    says hover was commanded, so the design predicts the spin-up through its lag model.
    """

    def __init__(self, params: QuadrotorParams, *, hover_thrust: float | None = None,
                 rotor_order: Any = None) -> None:
        _check_params(params)
        order = (0, 1, 2, 3) if rotor_order is None else tuple(int(i) for i in rotor_order)
        if sorted(order) != [0, 1, 2, 3]:
            raise ValueError(f"Parameter rotor_order must be a permutation of 0..3, got {order}")
        self._order = list(order)
        self._mix = params.mixer()
        ht = params.weight if hover_thrust is None else float(hover_thrust)
        if not ht > 0:
            raise ValueError(f"Parameter hover_thrust must be > 0 (N), got {hover_thrust!r}")
        self.hover_thrust = ht
        self.reset()

    def reset(self) -> None:
        """Rotors stopped."""
        self._wrench = np.array([-self.hover_thrust, 0.0, 0.0, 0.0])

    def read(self, rotor_speeds: Any) -> None:
        """Take RotorPy's rotor speeds (rad/s, its numbering), shape (4,)."""
        w = as_float_array("rotor_speeds", rotor_speeds, shape=(4,))[self._order] / RPM_TO_RAD_S
        out = self._mix @ (w * w)
        out[0] -= self.hover_thrust
        self._wrench = out

    @property
    def actuator_wrench(self) -> FloatArray:
        """The delivered ``[T - hover_thrust, tau]`` at the last :meth:`read`, shape (4,)."""
        return self._wrench.copy()

    @property
    def last_applied(self) -> FloatArray:
        """The same (for providers that read ``last_applied``)."""
        return self._wrench.copy()

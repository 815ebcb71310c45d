"""The controller's input in physical units: total thrust and torques, and rotor speeds.

The controller works with the hover deviation ``u = [T - m g, tau_phi, tau_theta, tau_psi]``
(N, N m; ``u = 0`` is hover). A flight controller wants the total thrust ``T`` (N) or the
rotor speeds (rpm) of the vehicle's frame; these functions convert, both ways.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lagmpc.control import OutputMap
from lagmpc.validation import FloatArray, as_float_array

from .params import QuadrotorParams

__all__ = ["rotor_speed_map", "rotor_speeds", "thrust_and_torques", "wrench_to_input"]


def thrust_and_torques(u: Any, params: QuadrotorParams) -> FloatArray:
    """``[T, tau_phi, tau_theta, tau_psi]`` (N, N m) from the controller's ``u``, shape (4,).

    Examples
    --------
    >>> p = QuadrotorParams()
    >>> float(thrust_and_torques([0.0, 0.0, 0.0, 0.0], p)[0]) == p.weight
    True
    """
    w = as_float_array("u", u, shape=(4,)).copy()
    w[0] += params.weight
    return w


def wrench_to_input(wrench: Any, params: QuadrotorParams) -> FloatArray:
    """The controller's ``u`` from ``[T, tau_phi, tau_theta, tau_psi]`` (N, N m), shape (4,)."""
    u = as_float_array("wrench", wrench, shape=(4,)).copy()
    u[0] -= params.weight
    return u


def rotor_speeds(u: Any, params: QuadrotorParams, *, saturate: bool = True) -> FloatArray:
    """Rotor speeds (rpm, shape (4,)) that realise ``u`` through the frame's mixer.

    With ``saturate`` (default) each squared speed is clipped to ``[0, omega_max^2]``, as the
    nonlinear plant does; otherwise a wrench that needs a negative squared speed is an error.

    Raises
    ------
    ValueError
        If ``saturate`` is false and ``u`` cannot be realised by rotors spinning forwards.
    """
    w2 = np.linalg.solve(params.mixer(), thrust_and_torques(u, params))
    if saturate:
        w2 = np.clip(w2, 0.0, params.max_rotor_speed**2)
    elif (w2 < 0).any():
        raise ValueError(f"Parameter u needs a negative squared rotor speed: {w2}")
    return np.sqrt(w2)


def rotor_speed_map(params: QuadrotorParams) -> OutputMap:
    """The frame's mixer as an :class:`~lagmpc.control.OutputMap`: rotor speeds (rpm) from the
    controller's ``u``, ``sqrt(clip(mixer^-1 (u + [m g, 0, 0, 0]), 0, omega_max^2))``, as
    :func:`rotor_speeds` computes (for the generated flight controller's ``v``)."""
    Minv = np.linalg.inv(params.mixer())
    k = Minv.shape[0]
    return OutputMap(matrix=Minv, offset=Minv @ np.array([params.weight, 0.0, 0.0, 0.0]),
                     lower=np.zeros(k), upper=np.full(k, params.max_rotor_speed**2), sqrt=True)

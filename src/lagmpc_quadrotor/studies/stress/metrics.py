"""The stress protocol's scores of one flight (written once; tests pin them).

For a flight with samples ``k = 0..K`` at ``t_k`` and position error
``e_k = |x_k - x_ref,k|`` (m, 3-D):

* **success** -- the whole duration was flown (no flip past 90 degrees of tilt, no RotorPy
  safety exit: a velocity component above 20 m/s or a body rate above 100 rad/s, no
  non-finite state) *and* ``max e_k <= ERROR_BOUND`` over the steady window
  ``t_k >= steady_from``;
* **RMSE (whole trial)** -- ``sqrt(mean_k e_k^2)`` over every sample, the start-up included
  (the benchmark's score);
* **steady RMSE** -- the same over the steady window;
* **max tilt** -- the largest angle between the body z axis and the vertical, degrees;
* **effort** -- ``sqrt(mean_{k,i} (k_eta w_cmd,i,k^2 - m g / 4)^2)``, N: the RMS deviation of
  the commanded rotor thrusts (clipped to the rotor-speed limits) from their hover share, on
  the believed vehicle;
* **model error** -- the RMS over the steady window of ``|a_lin - a_nl| / g``: the hover
  linearisation our designs predict with (``(g theta, -g phi, (T - m g) / m)`` in RotorPy's
  world, at the measured attitude and rotor thrust) against the rigid body's
  ``T R e3 / m - g e3`` at the same point, i.e. how far the flown states are from where the
  design's model holds (drag and disturbances are not in either); **model error max** -- its
  largest value over the whole flight (the start-up included).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ...rotorpy.flight import FlightExit, FlightRecord

__all__ = ["METRIC_KEYS", "hover_model_error", "score_flight"]

METRIC_KEYS = ("success", "completed", "exit", "message", "rmse", "rmse_steady",
               "max_error_steady", "max_tilt_deg", "effort_N", "model_error",
               "model_error_max", "flown_s")
"""The columns :func:`score_flight` returns."""


def hover_model_error(q: FloatArray, thrust: FloatArray, mass: float, g: float = 9.81
                      ) -> FloatArray:
    """``|a_lin - a_nl| / g`` per sample (module docstring).

    Parameters
    ----------
    q : ndarray, shape (K, 4)
        Quaternions ``[i, j, k, w]``.
    thrust : ndarray, shape (K,)
        Collective rotor thrust, N.
    mass : float
        kg (the believed vehicle's).
    g : float
        m/s^2.

    Returns
    -------
    ndarray, shape (K,)
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = (q[:, i] / np.linalg.norm(q, axis=1) for i in range(4))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    b3 = np.column_stack([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)])
    a_nl = (thrust / mass)[:, None] * b3 - np.array([0.0, 0.0, g])
    a_lin = np.column_stack([g * pitch, -g * roll, thrust / mass - g])
    return np.sqrt(np.sum((a_lin - a_nl) ** 2, axis=1)) / g


def score_flight(rec: FlightRecord, *, duration: float, steady_from: float,
                 error_bound: float, believed: Mapping[str, Any]) -> dict[str, Any]:
    """The scores of a flight (module docstring): the columns of :data:`METRIC_KEYS`.

    Parameters
    ----------
    rec : FlightRecord
    duration : float
        The trial's planned duration, s.
    steady_from : float
        Start of the steady window, s.
    error_bound : float
        m.
    believed : mapping
        The RotorPy ``quad_params`` the controllers are told (``k_eta``, ``mass``,
        ``rotor_speed_max``).

    Returns
    -------
    dict
        ``success``, ``completed`` (bool); ``exit``, ``message`` (str); ``rmse``,
        ``rmse_steady``, ``max_error_steady`` (m), ``max_tilt_deg``, ``effort_N``,
        ``model_error``, ``model_error_max``, ``flown_s`` (s) -- NaN where the flight ended
        before the window.
    """
    e = rec.position_error
    t = rec.t
    steady = t >= steady_from - 1e-9
    completed = rec.exit is FlightExit.COMPLETED and t[-1] >= duration - 1e-9
    max_steady = float(e[steady].max()) if steady.any() else math.nan
    success = bool(completed and max_steady <= error_bound)
    k_eta, m = float(believed["k_eta"]), float(believed["mass"])
    g = 9.81
    if rec.cmd_motor_speeds.size:
        w = np.clip(rec.cmd_motor_speeds, 0.0, float(believed["rotor_speed_max"]))
        effort = float(np.sqrt(np.mean((k_eta * w * w - m * g / 4.0) ** 2)))
    else:
        effort = math.nan
    thrust = k_eta * np.sum(rec.rotor_speeds ** 2, axis=1)
    me = hover_model_error(rec.q, thrust, m, g)
    return {
        "success": success,
        "completed": bool(completed),
        "exit": rec.exit.value,
        "message": rec.message,
        "rmse": float(np.sqrt(np.mean(e * e))),
        "rmse_steady": float(np.sqrt(np.mean(e[steady] ** 2))) if steady.any() else math.nan,
        "max_error_steady": max_steady,
        "max_tilt_deg": float(rec.tilt_deg.max()),
        "effort_N": effort,
        "model_error": float(np.sqrt(np.mean(me[steady] ** 2))) if steady.any() else math.nan,
        "model_error_max": float(np.max(me)),
        "flown_s": float(t[-1]),
    }

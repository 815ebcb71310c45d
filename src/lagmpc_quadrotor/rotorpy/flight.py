"""One RotorPy flight of any RotorPy controller: the loop of RotorPy's ``simulate``, lean.

:func:`fly` steps a RotorPy vehicle at a fixed rate with a controller of RotorPy's interface
(``update(t, state, flat_output) -> dict``, read for ``cmd_motor_speeds``), a reference
(``flat_output(t)``), an optional wind (``wind(t, x)``, m/s, z-up world), an optional
external wrench (``disturbance(t) -> (force, torque)``) and an optional delay line on the rotor
commands. It records what the metrics need and stops at RotorPy's safety exits, at a
non-finite state, at a flip or when ``terminate`` says so.

Timing within a step ``k`` (``t_k = k h``): the controller sees the state at ``t_k`` and the
reference at ``t_k``; the wind and the wrench of ``t_k`` and the command of ``d`` steps ago are
held over ``[t_k, t_{k+1})`` (RotorPy's own loop reads the wind at ``t_{k+1}``; the lagmpc
plants read it at the start of the step, and so does this loop).
"""

from __future__ import annotations

import enum
import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

__all__ = ["FlightExit", "FlightRecord", "fly", "true_tilt_deg"]

MAX_SPEED = 20.0
"""m/s: RotorPy's safety exit on any velocity component (``OVER_SPEED``)."""
MAX_SPIN = 100.0
"""rad/s: RotorPy's safety exit on any body rate (``OVER_SPIN``)."""


class FlightExit(enum.Enum):
    """How a flight ended."""

    COMPLETED = "completed"
    """The whole duration was flown."""
    OVER_SPEED = "over_speed"
    """A velocity component passed 20 m/s (RotorPy's safety exit)."""
    OVER_SPIN = "over_spin"
    """A body rate passed 100 rad/s (RotorPy's safety exit)."""
    FLIPPED = "flipped"
    """The body z axis pointed below the horizon (tilt > 90 degrees)."""
    NON_FINITE = "non_finite"
    """The state or the command became NaN or infinite."""
    TERMINATED = "terminated"
    """The caller's ``terminate`` stopped it (e.g. an error bound)."""


@dataclass(frozen=True, eq=False)
class FlightRecord:
    """A flight's samples ``k = 0..K`` (states) and steps ``k = 0..K-1`` (commands).

    Attributes
    ----------
    t : ndarray, shape (K+1,)
        s.
    x, v : ndarray, shape (K+1, 3)
        Position (m) and velocity (m/s), RotorPy's z-up world.
    q : ndarray, shape (K+1, 4)
        Attitude quaternion ``[i, j, k, w]``.
    w : ndarray, shape (K+1, 3)
        Body rates, rad/s (FLU).
    rotor_speeds : ndarray, shape (K+1, 4)
        rad/s, as in the state (after the motor noise, if any).
    x_ref : ndarray, shape (K+1, 3)
        The reference position, m.
    cmd_motor_speeds : ndarray, shape (K, 4)
        The commands the controller returned (before the delay line), rad/s.
    step_time : ndarray, shape (K,)
        Wall time of each ``controller.update``, s.
    exit : FlightExit
    message : str
    """

    t: FloatArray
    x: FloatArray
    v: FloatArray
    q: FloatArray
    w: FloatArray
    rotor_speeds: FloatArray
    x_ref: FloatArray
    cmd_motor_speeds: FloatArray
    step_time: FloatArray
    exit: FlightExit
    message: str

    @property
    def completed(self) -> bool:
        """Whether the whole duration was flown."""
        return self.exit is FlightExit.COMPLETED

    @property
    def position_error(self) -> FloatArray:
        """``|x - x_ref|`` per sample, m, shape (K+1,)."""
        return np.sqrt(np.sum((self.x - self.x_ref) ** 2, axis=1))

    @property
    def tilt_deg(self) -> FloatArray:
        """Angle between the body z axis and the vertical per sample, degrees, (K+1,)."""
        return true_tilt_deg(self.q)


def true_tilt_deg(q: Any) -> FloatArray:
    """The tilt ``acos(R_33)`` of quaternions ``[i, j, k, w]`` (shape (K, 4) or (4,)), deg."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n2 = np.sum(q * q, axis=1)
    r33 = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2) / n2
    return np.rad2deg(np.arccos(np.clip(r33, -1.0, 1.0)))


def _check(state: Mapping[str, Any], flips: bool) -> FlightExit | None:
    for k in ("x", "v", "q", "w", "rotor_speeds"):
        if not np.all(np.isfinite(state[k])):
            return FlightExit.NON_FINITE
    if np.any(np.abs(state["v"]) > MAX_SPEED):
        return FlightExit.OVER_SPEED
    if np.any(np.abs(state["w"]) > MAX_SPIN):
        return FlightExit.OVER_SPIN
    q = state["q"]
    if flips and float(q[0] * q[0] + q[1] * q[1]) > 0.5 * float(q @ q):  # R_33 < 0
        return FlightExit.FLIPPED
    return None


def fly(vehicle: Any, controller: Any, flat_output: Callable[[float], Mapping[str, Any]], *,
        initial_state: Mapping[str, Any], duration: float, dt: float = 0.01,
        wind: Callable[[float, FloatArray], Any] | None = None,
        disturbance: Callable[[float], tuple[Any, Any]] | None = None, delay_steps: int = 0,
        terminate: Callable[[float, Mapping[str, Any], Mapping[str, Any]], str | None]
        | None = None, stop_at_flip: bool = True) -> FlightRecord:
    """Fly ``controller`` on ``vehicle`` for ``duration`` seconds at steps of ``dt``.

    Parameters
    ----------
    vehicle : rotorpy.vehicles.multirotor.Multirotor
        With ``control_abstraction='cmd_motor_speeds'``; a
        :class:`~lagmpc_quadrotor.rotorpy.disturbed.DisturbedMultirotor` for ``disturbance``.
    controller : object
        RotorPy's interface: ``update(t, state, flat_output)`` returning ``cmd_motor_speeds``
        (rad/s, shape (4,)).
    flat_output : callable
        ``flat_output(t)``: RotorPy's flat-output dict (``x``, ``x_dot``, ...).
    initial_state : mapping
        RotorPy's state dict at ``t = 0``.
    duration : float
        s, > 0.
    dt : float
        The simulator step, s (default 0.01: 100 Hz).
    wind : callable, optional
        ``wind(t, x) -> (3,)`` m/s, RotorPy's world (held over each step).
    disturbance : callable, optional
        ``disturbance(t) -> (force (3,) N world, torque (3,) N m body)``, held over each step.
    delay_steps : int
        Steps between computing a command and applying it (``>= 0``); until the first command
        arrives the rotors are commanded to 0 (the start with stopped rotors stays stopped).
    terminate : callable, optional
        ``terminate(t, state, flat_output) -> reason or None``, checked after each step.
    stop_at_flip : bool
        Stop with ``FLIPPED`` once the tilt passes 90 degrees (default; ``False`` flies on, e.g.
        to recover from a large initial attitude).

    Returns
    -------
    FlightRecord

    Raises
    ------
    ValueError
        A bad ``duration``, ``dt`` or ``delay_steps``, a vehicle with another control
        abstraction, a disturbance on a vehicle without an external wrench.
    """
    duration, dt = float(duration), float(dt)
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"Parameter duration must be > 0 (s), got {duration!r}")
    if not (math.isfinite(dt) and 0 < dt <= duration):
        raise ValueError(f"Parameter dt must be in (0, duration] (s), got {dt!r}")
    if isinstance(delay_steps, bool) or not isinstance(delay_steps, int) or delay_steps < 0:
        raise ValueError(f"Parameter delay_steps must be an integer >= 0, got {delay_steps!r}")
    if getattr(vehicle, "control_abstraction", None) != "cmd_motor_speeds":
        raise ValueError("Parameter vehicle must use control_abstraction='cmd_motor_speeds', "
                         f"got {getattr(vehicle, 'control_abstraction', None)!r}")
    if disturbance is not None and not hasattr(vehicle, "external_force"):
        raise ValueError("Parameter disturbance needs a vehicle with an external wrench "
                         "(DisturbedMultirotor)")
    K = round(duration / dt)
    state = {k: np.array(v, dtype=float) for k, v in initial_state.items()}
    n = K + 1
    rec = {k: np.full((n, m), np.nan) for k, m in (("x", 3), ("v", 3), ("q", 4), ("w", 3),
                                                 ("rotor_speeds", 4), ("x_ref", 3))}
    cmds = np.full((K, 4), np.nan)
    times = np.zeros(K)
    queue: deque[FloatArray] = deque(np.zeros(4) for _ in range(delay_steps))
    exit_, message, k_done = FlightExit.COMPLETED, f"completed {K} steps", 0

    def store(i: int, flat: Mapping[str, Any]) -> None:
        for key in ("x", "v", "q", "w", "rotor_speeds"):
            rec[key][i] = state[key]
        rec["x_ref"][i] = flat["x"]

    flat = flat_output(0.0)
    for k in range(K):
        t = k * dt
        store(k, flat)
        t0 = time.perf_counter()
        cmd = np.asarray(controller.update(t, state, flat)["cmd_motor_speeds"], dtype=float)
        times[k] = time.perf_counter() - t0
        if cmd.shape != (4,):
            raise ValueError(f"The controller's cmd_motor_speeds has shape {cmd.shape} but "
                             "should be (4,)")
        cmds[k] = cmd
        if not np.all(np.isfinite(cmd)):
            exit_, message = FlightExit.NON_FINITE, f"non-finite rotor command at t = {t:g} s"
            break
        queue.append(cmd)
        applied = queue.popleft()
        if disturbance is not None:
            f, m = disturbance(t)
            vehicle.external_force = np.asarray(f, dtype=float)
            vehicle.external_torque = np.asarray(m, dtype=float)
        if wind is not None:
            state["wind"] = np.asarray(wind(t, state["x"]), dtype=float)
        state = vehicle.step(state, {"cmd_motor_speeds": applied}, dt)
        k_done = k + 1
        flat = flat_output(k_done * dt)
        why = _check(state, stop_at_flip)
        if why is None and terminate is not None:
            reason = terminate(k_done * dt, state, flat)
            if reason is not None:
                why, message = FlightExit.TERMINATED, f"{reason} at t = {k_done * dt:g} s"
        if why is not None:
            exit_ = why
            if why is not FlightExit.TERMINATED:
                message = f"{why.value} at t = {k_done * dt:g} s"
            break
    store(k_done, flat)
    s = slice(0, k_done + 1)
    return FlightRecord(t=dt * np.arange(k_done + 1, dtype=np.float64), x=rec["x"][s],
                        v=rec["v"][s], q=rec["q"][s], w=rec["w"][s],
                        rotor_speeds=rec["rotor_speeds"][s], x_ref=rec["x_ref"][s],
                        cmd_motor_speeds=cmds[:k_done], step_time=times[:k_done], exit=exit_,
                        message=message)

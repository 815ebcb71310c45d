"""The stress protocol's references, defined in RotorPy's z-up world.

Each is a lagmpc :class:`~lagmpc_quadrotor.trajectories.Trajectory` (NED, for our designs'
preview windows: RotorPy's world times ``M = diag(1, -1, -1)``) and a RotorPy reference
(:meth:`StressReference.flat_output`, with jerk and snap for the geometric controllers'
feedforward). Yaw is 0 throughout.

* :class:`Hover` -- hold the origin.
* :class:`BenchmarkCircle` -- the benchmark's circle: centre (-2, 0, 0), radius 2 m, 0.2 Hz in
  the horizontal plane (2.51 m/s, 3.16 m/s^2), through the origin at ``t = 0`` already moving
  at 2.51 m/s along +y.
* :class:`MinimumJerk` -- the benchmark's random reference: a minimum-jerk quintic per axis
  from rest at the origin to a final position, velocity and acceleration over 5 s (continued
  at constant acceleration after its end, for the preview windows).
* :class:`RampedCurve` -- a circle or a lemniscate (of Gerono) flown at a given peak speed,
  reached from rest at the origin by a smooth speed ramp (the speed sweep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from lagmpc.validation import FloatArray

from ...trajectories import Trajectory

__all__ = ["BenchmarkCircle", "Hover", "MinimumJerk", "RampedCurve", "StressReference"]

_M = np.array([1.0, -1.0, -1.0])


class StressReference(Trajectory):
    """Base class: :meth:`StressReference.derivatives` gives position and four derivatives in
    RotorPy's world."""

    def derivatives(self, t: FloatArray) -> FloatArray:  # pragma: no cover - abstract
        """Position, velocity, acceleration, jerk and snap at times ``t`` (K,), RotorPy's
        z-up world, m/s^k, shape (5, K, 3)."""
        raise NotImplementedError

    def _position(self, t: FloatArray) -> tuple[FloatArray, ...]:
        d = self.derivatives(t)
        return d[0] * _M, d[1] * _M, d[2] * _M, d[3] * _M

    def flat_output(self, t: float) -> dict[str, Any]:
        """RotorPy's flat-output dict at time ``t`` (s)."""
        d = self.derivatives(np.array([float(t)]))[:, 0, :]
        return {"x": d[0], "x_dot": d[1], "x_ddot": d[2], "x_dddot": d[3], "x_ddddot": d[4],
                "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}


@dataclass(frozen=True)
class Hover(StressReference):
    """Hold the origin."""

    kind: ClassVar[str] = "hover"

    def derivatives(self, t: FloatArray) -> FloatArray:
        """Zeros, shape (5, K, 3)."""
        return np.zeros((5, np.size(t), 3))


@dataclass(frozen=True)
class BenchmarkCircle(StressReference):
    """``c + R (cos wt, sin wt, 0)`` with ``c = (-R, 0, 0)``: through the origin at ``t = 0``.

    Parameters
    ----------
    radius : float
        m (benchmark: 2).
    frequency : float
        Laps per second, Hz (benchmark: 0.2).
    """

    kind: ClassVar[str] = "benchmark-circle"
    radius: float = 2.0
    frequency: float = 0.2

    def __post_init__(self) -> None:
        for name in ("radius", "frequency"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Parameter {name} must be > 0, got {v!r}")

    @property
    def speed(self) -> float:
        """m/s."""
        return 2 * math.pi * self.frequency * self.radius

    def derivatives(self, t: FloatArray) -> FloatArray:
        """See :meth:`StressReference.derivatives`."""
        w, R = 2 * math.pi * self.frequency, self.radius
        c, s = np.cos(w * np.asarray(t, dtype=float)), np.sin(w * np.asarray(t, dtype=float))
        out = np.zeros((5, c.size, 3))
        out[0, :, 0], out[0, :, 1] = R * c - R, R * s
        for k in range(1, 5):  # d^k/dt^k (cos, sin) = w^k (cos, sin)(wt + k pi/2)
            ck, sk = math.cos(k * math.pi / 2), math.sin(k * math.pi / 2)
            out[k, :, 0] = R * w**k * (c * ck - s * sk)
            out[k, :, 1] = R * w**k * (s * ck + c * sk)
        return out


@dataclass(frozen=True)
class MinimumJerk(StressReference):
    """A minimum-jerk quintic per axis from rest at the origin to ``(p_f, v_f, a_f)`` at
    ``duration`` (Mueller's rapid primitive without its feasibility test, as the benchmark);
    after ``duration`` it continues at the constant acceleration ``a_f``.

    Parameters
    ----------
    final_position, final_velocity, final_acceleration : tuple of 3 float
        m, m/s, m/s^2 (RotorPy's world).
    duration : float
        s.
    """

    kind: ClassVar[str] = "random"
    final_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    final_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    final_acceleration: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"Parameter duration must be > 0 (s), got {self.duration!r}")
        T = self.duration
        # p(t) = sum_k c_k t^k, k = 0..5, with p(0) = p'(0) = p''(0) = 0
        A = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4],
                      [6 * T, 12 * T**2, 20 * T**3]])
        rhs = np.array([self.final_position, self.final_velocity, self.final_acceleration],
                       dtype=float)
        coef = np.zeros((6, 3))
        coef[3:] = np.linalg.solve(A, rhs)
        object.__setattr__(self, "_coef", coef)

    def derivatives(self, t: FloatArray) -> FloatArray:
        """See :meth:`StressReference.derivatives`."""
        t = np.asarray(t, dtype=float)
        T = self.duration
        tc = np.minimum(t, T)
        coef: FloatArray = self._coef  # type: ignore[attr-defined]
        out = np.zeros((5, t.size, 3))
        for k in range(5):  # the k-th derivative of the polynomial at tc
            for n in range(k, 6):
                f = math.factorial(n) / math.factorial(n - k)
                out[k] += f * np.outer(tc ** (n - k), coef[n])
        late = t > T
        if np.any(late):  # constant acceleration beyond the end
            dt = (t[late] - T)[:, None]
            p, v, a = out[0, late], out[1, late], out[2, late]
            out[0, late] = p + v * dt + 0.5 * a * dt * dt
            out[1, late] = v + a * dt
            out[3, late] = 0.0
            out[4, late] = 0.0
        return out


def _smoothstep(tau: FloatArray) -> FloatArray:
    """``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` on [0, 1] and its first three derivatives
    in ``tau``, shape (4, K); 1, 0, 0, 0 after 1."""
    tau = np.clip(tau, 0.0, 1.0)
    return np.array([10 * tau**3 - 15 * tau**4 + 6 * tau**5,
                     30 * tau**2 - 60 * tau**3 + 30 * tau**4,
                     60 * tau - 180 * tau**2 + 120 * tau**3,
                     60 - 360 * tau + 360 * tau**2])


@dataclass(frozen=True)
class RampedCurve(StressReference):
    """A closed curve ``p(theta)`` flown at a peak speed reached by a smooth ramp from rest.

    The phase rate is ``theta'(t) = Omega s(t / ramp)`` with ``s`` the quintic smoothstep
    (0 at rest, 1 from ``ramp`` on), so the reference starts at rest at the origin and flies
    at constant ``theta' = Omega`` after the ramp. ``shape``:

    * ``"circle"``: ``p = (R cos theta - R, R sin theta, 0)``, speed ``R Omega``;
    * ``"lemniscate"`` (of Gerono): ``p = (R sin theta, R sin(2 theta) / 2, 0)``, lobes
      ``+-R`` along x, ``+-R/2`` along y; peak speed ``sqrt(2) R Omega`` at the crossing.

    Parameters
    ----------
    shape : {"circle", "lemniscate"}
    radius : float
        ``R``, m.
    speed : float
        Peak speed after the ramp, m/s (``Omega`` follows from it).
    ramp : float
        Ramp duration, s (> 0).
    """

    kind: ClassVar[str] = "ramped"
    shape: str = "circle"
    radius: float = 3.0
    speed: float = 1.0
    ramp: float = 2.0

    def __post_init__(self) -> None:
        if self.shape not in ("circle", "lemniscate"):
            raise ValueError(f"Parameter shape must be 'circle' or 'lemniscate', got "
                             f"{self.shape!r}")
        for name in ("radius", "speed", "ramp"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Parameter {name} must be > 0, got {v!r}")

    @property
    def omega(self) -> float:
        """``Omega``, rad/s."""
        k = 1.0 if self.shape == "circle" else math.sqrt(2.0)
        return self.speed / (k * self.radius)

    @property
    def lap_time(self) -> float:
        """One lap at full speed, s."""
        return 2 * math.pi / self.omega

    def _phase(self, t: FloatArray) -> FloatArray:
        """``theta`` and its first four derivatives, shape (5, K)."""
        t = np.asarray(t, dtype=float)
        Om, T = self.omega, self.ramp
        s = _smoothstep(t / T)
        tau = np.clip(t / T, 0.0, 1.0)
        # the integral of s over [0, tau], times T, plus the constant-rate part after the ramp
        integral = T * (2.5 * tau**4 - 3 * tau**5 + tau**6) + np.maximum(t - T, 0.0)
        return np.array([Om * integral, Om * s[0], Om * s[1] / T, Om * s[2] / T**2,
                         Om * s[3] / T**3 * (t < T)])

    def _curve(self, th: FloatArray) -> FloatArray:
        """``p(theta)`` and its first four derivatives in ``theta``, shape (5, K, 3)."""
        R = self.radius
        out = np.zeros((5, th.size, 3))
        for k in range(5):
            ph = k * math.pi / 2
            if self.shape == "circle":
                out[k, :, 0] = R * np.cos(th + ph)
                out[k, :, 1] = R * np.sin(th + ph)
            else:
                out[k, :, 0] = R * np.sin(th + ph)
                out[k, :, 1] = 0.5 * R * 2.0**k * np.sin(2 * th + ph)
        if self.shape == "circle":
            out[0, :, 0] -= R
        return out

    def derivatives(self, t: FloatArray) -> FloatArray:
        """See :meth:`StressReference.derivatives` (Faa di Bruno up to the snap)."""
        th = self._phase(t)
        c = self._curve(th[0])
        t1, t2, t3, t4 = (th[i][:, None] for i in range(1, 5))
        out = np.empty_like(c)
        out[0] = c[0]
        out[1] = c[1] * t1
        out[2] = c[2] * t1**2 + c[1] * t2
        out[3] = c[3] * t1**3 + 3 * c[2] * t1 * t2 + c[1] * t3
        out[4] = (c[4] * t1**4 + 6 * c[3] * t1**2 * t2 + c[2] * (3 * t2**2 + 4 * t1 * t3)
                  + c[1] * t4)
        return out

"""The stress protocol's disturbance generators, each a pure function of its intensity and a
seeded generator (RotorPy's z-up world, SI units).

* :func:`toggle_times` -- the benchmark's pulse timing: ``k`` in {1, 2, 3, 4} switching times
  drawn uniformly in [0.5, 4.5] s at least 0.5 s apart; the disturbance starts *off* and flips
  at each (an odd ``k`` leaves it on at the end).
* :class:`Pulses` -- a constant vector switched on and off at those times (the external force,
  world frame, N, and the external torque, body frame, N m).
* :func:`sphere_direction`, :func:`horizontal_direction` -- uniform unit vectors.
* :class:`GustyWind` -- a mean wind of a given speed in a random horizontal direction plus
  Dryden gusts of MIL-F-8785C's low-altitude model at 2 m: ``sigma_u = sigma_v = 0.2 W``,
  ``sigma_w = 0.1 W``, ``L_u = L_v = 15.4 m``, ``L_w = 2 m``, airspeed ``max(1, W)``, sampled
  every simulator step, the longitudinal gust along the mean wind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ...vehicle.wind import DrydenGusts

__all__ = ["GUST_LENGTH", "GUST_RATIO", "GustyWind", "Pulses", "horizontal_direction",
           "sphere_direction", "toggle_times"]

GUST_RATIO = (0.2, 0.2, 0.1)
"""Gust intensities per unit of mean wind speed (u along the wind, v across, w vertical)."""
GUST_LENGTH = (15.4, 15.4, 2.0)
"""Dryden scale lengths at 2 m altitude (MIL-F-8785C low altitude), m."""


def toggle_times(rng: np.random.Generator, *, t_min: float = 0.5, t_max: float = 4.5,
                 spacing: float = 0.5, max_count: int = 4) -> tuple[float, ...]:
    """The switching times of a pulsed disturbance, s, sorted.

    ``k`` is drawn uniformly from ``1..max_count``, then ``k`` times uniformly in
    ``[t_min, t_max]``, redrawn until consecutive times are at least ``spacing`` apart.
    """
    k = int(rng.integers(1, max_count + 1))
    for _ in range(10_000):
        t = np.sort(rng.uniform(t_min, t_max, k))
        if k == 1 or float(np.min(np.diff(t))) >= spacing:
            return tuple(float(x) for x in t)
    raise ValueError(f"Parameters t_min, t_max, spacing leave no room for {k} toggles")


def sphere_direction(rng: np.random.Generator) -> FloatArray:
    """A unit vector uniform on the sphere, shape (3,)."""
    v = rng.standard_normal(3)
    return v / float(np.linalg.norm(v))


def horizontal_direction(rng: np.random.Generator) -> FloatArray:
    """A unit vector uniform on the horizontal circle, shape (3,)."""
    a = float(rng.uniform(0.0, 2.0 * math.pi))
    return np.array([math.cos(a), math.sin(a), 0.0])


@dataclass(frozen=True)
class Pulses:
    """A constant ``vector`` that is off before the first toggle and flips at each toggle.

    Parameters
    ----------
    vector : array_like, shape (3,)
        The value while on (N or N m).
    toggles : tuple of float
        Switching times, s, increasing.
    """

    vector: Any
    toggles: tuple[float, ...]

    def __post_init__(self) -> None:
        v = np.asarray(self.vector, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"Parameter vector must be 3 finite numbers, got {self.vector!r}")
        if any(b <= a for a, b in zip(self.toggles, self.toggles[1:], strict=False)):
            raise ValueError(f"Parameter toggles must increase, got {self.toggles!r}")
        v.setflags(write=False)
        object.__setattr__(self, "vector", v)

    def is_on(self, t: float) -> bool:
        """Whether the disturbance acts at time ``t`` (s)."""
        return sum(1 for s in self.toggles if s <= t + 1e-12) % 2 == 1

    def __call__(self, t: float) -> FloatArray:
        """The vector at ``t`` (zeros while off), shape (3,)."""
        return np.array(self.vector) if self.is_on(t) else np.zeros(3)


class GustyWind:
    """Mean wind plus Dryden gusts (module docstring), as ``wind(t, x) -> (3,)`` m/s.

    Parameters
    ----------
    speed : float
        Mean wind speed ``W``, m/s (>= 0; 0 is still air).
    direction : array_like, shape (3,)
        Horizontal unit vector of the mean wind.
    dt : float
        Gust sampling period, s (the simulator step).
    seed : int
        Seed of the gusts.
    """

    def __init__(self, speed: float, direction: Any, *, dt: float, seed: int) -> None:
        W = float(speed)
        if not (math.isfinite(W) and W >= 0):
            raise ValueError(f"Parameter speed must be >= 0 (m/s), got {speed!r}")
        d = np.asarray(direction, dtype=float)
        if d.shape != (3,) or abs(float(np.linalg.norm(d)) - 1.0) > 1e-9 or abs(d[2]) > 1e-12:
            raise ValueError(f"Parameter direction must be a horizontal unit vector, got "
                             f"{direction!r}")
        self.speed, self.direction, self.dt = W, d, float(dt)
        self._basis = np.column_stack([d, np.array([-d[1], d[0], 0.0]), [0.0, 0.0, 1.0]])
        self._gusts = (DrydenGusts([r * W for r in GUST_RATIO], GUST_LENGTH, max(1.0, W), dt,
                                   seed=int(seed)) if W > 0 else None)
        self._samples: list[FloatArray] = []

    def __call__(self, t: float, x: Any = None) -> FloatArray:
        """The wind of simulator step ``floor(t / dt)``, RotorPy's world, m/s, shape (3,)."""
        k = max(0, math.floor(float(t) / self.dt + 1e-6))
        if self._gusts is None:
            return self.speed * self.direction
        while len(self._samples) <= k:
            self._samples.append(self._basis @ self._gusts.next())
        return self.speed * self.direction + self._samples[k]

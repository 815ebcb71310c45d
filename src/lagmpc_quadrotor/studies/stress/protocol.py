"""The stress protocol: experiments, intensity axes, the trial and its seeded set-up.

A trial is one flight from rest with the rotors stopped (the benchmark's start) of one
controller on one reference under one experiment at one intensity, seeded. Its configuration
is a plain dict (the campaign's base configuration with one design point,
:data:`TRIAL_KEYS`); :func:`trial_setup` turns it into the vehicle, the disturbances and the
reference, from independent random streams of its seed (:func:`stream`), so that

* the same seed draws the same random reference, wind direction, gusts, pulse times and
  damaged rotor in every experiment and for every controller (common random numbers);
* any trial is re-run alone from its configuration.

Experiments (:data:`EXPERIMENTS`; the intensity at which each equals the nominal trial is
flown once, as ``nominal``, and shared by every curve):

=============  ==========================================================================
``wind``       mean wind speed (m/s) in a random horizontal direction + Dryden gusts
``mass``       the flown vehicle's mass over the one the controllers are told (x)
``inertia``    likewise for the three moments of inertia (x)
``force``      a world-frame force of this magnitude (N), random direction, pulsed
``torque``     a body-frame torque of this magnitude (N m), random direction, pulsed
``rotor``      efficiency loss of one random rotor (thrust and drag torque x (1 - loss))
``delay``      computation + actuation delay on every rotor command (ms, 10 ms steps)
``speed``      peak speed (m/s) of a ramped circle (R 3 m) and lemniscate (R 3 m)
``tilt``       the robust design's tilt limit (deg) on the benchmark circle, nominal
=============  ==========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .disturbances import GustyWind, Pulses, horizontal_direction, sphere_direction, toggle_times
from .references import BenchmarkCircle, Hover, MinimumJerk, RampedCurve, StressReference
from .vehicle import MOTOR_NOISE_STD, benchmark_quad_params

__all__ = ["DEFAULT_TILT_DEG", "DURATION", "ERROR_BOUND", "EXPERIMENTS", "FULL", "QUICK",
           "SIM_DT", "SPEED_RADIUS", "SPEED_TILT_DEG", "STEADY_FROM", "STREAMS",
           "SWEEP_TRAJECTORIES", "TRIAL_KEYS", "Experiment", "Grid", "TrialSetup",
           "protocol_options", "stream", "trial_setup"]

DURATION = 5.0
"""s: a trial (the benchmark's), except the speed sweep (ramp + one lap)."""
SIM_DT = 0.01
"""s: RotorPy's step (100 Hz); the baselines run at this rate, our designs at their own."""
STEADY_FROM = 2.0
"""s: start of the steady window (the speed sweep: the end of its ramp)."""
ERROR_BOUND = 1.0
"""m: success needs the 3-D position error to stay within this over the steady window."""
DEFAULT_TILT_DEG = 35.0
"""deg: the per-axis and cone tilt limit of our designs, except in the ``tilt`` experiment."""
SPEED_TILT_DEG = 60.0
"""deg: the tilt limit of the robust design's second run of the speed sweep
(``robust-preview@60``), so that the sweep shows where the hover linearisation, not the
limit, stops it."""
SPEED_RADIUS = 3.0
"""m: radius of the speed sweep's circle and half-length of its lemniscate."""
SWEEP_TRAJECTORIES = ("hover", "circle", "random")
"""The references of every experiment but ``speed`` (and ``tilt``: the circle)."""
TRIAL_KEYS = ("experiment", "intensity", "trajectory", "controller", "seed")
"""The keys of a trial configuration."""
STREAMS = {"motor": 1, "wind": 2, "pulse": 3, "rotor": 4, "reference": 5}
"""Stream ids of :func:`stream`."""


@dataclass(frozen=True)
class Experiment:
    """One intensity axis.

    Attributes
    ----------
    name, label, unit : str
    nominal : float or None
        The intensity at which the trial is the nominal one (``None``: no such point).
    intensities : tuple of float
        The axis, increasing, with the nominal value if any.
    trajectories : tuple of str
    """

    name: str
    label: str
    unit: str
    nominal: float | None
    intensities: tuple[float, ...]
    trajectories: tuple[str, ...] = SWEEP_TRAJECTORIES


@dataclass(frozen=True)
class Grid:
    """A protocol's axes, trials per point and controllers.

    Attributes
    ----------
    experiments : tuple of Experiment
    trials : int
        Seeded trials per point.
    speed_trials : int
        Seeded trials per speed-sweep point.
    tilt_limits : tuple of float
        The robust design's tilt limits of the ``tilt`` experiment (the best baseline's peak
        tilt is added in a second pass).
    """

    experiments: tuple[Experiment, ...]
    trials: int
    speed_trials: int
    tilt_limits: tuple[float, ...]

    def experiment(self, name: str) -> Experiment:
        """The experiment called ``name``."""
        for e in self.experiments:
            if e.name == name:
                return e
        raise ValueError(f"Parameter name must be one of "
                         f"{', '.join(e.name for e in self.experiments)}, got {name!r}")


def _axes(wind: tuple[float, ...], mass: tuple[float, ...], inertia: tuple[float, ...],
          force: tuple[float, ...], torque: tuple[float, ...], rotor: tuple[float, ...],
          delay: tuple[float, ...], speed: tuple[float, ...], trajectories: tuple[str, ...]
          ) -> tuple[Experiment, ...]:
    return (
        Experiment("wind", "mean wind speed (+ Dryden gusts)", "m/s", 0.0, wind, trajectories),
        Experiment("mass", "true mass / believed mass", "x", 1.0, mass, trajectories),
        Experiment("inertia", "true inertia / believed inertia", "x", 1.0, inertia,
                   trajectories),
        Experiment("force", "external force, pulsed (world frame)", "N", 0.0, force,
                   trajectories),
        Experiment("torque", "external torque, pulsed (body frame)", "N m", 0.0, torque,
                   trajectories),
        Experiment("rotor", "efficiency loss of one rotor", "", 0.0, rotor, trajectories),
        Experiment("delay", "computation + actuation delay", "ms", 0.0, delay, trajectories),
        Experiment("speed", "peak reference speed (ramped from rest)", "m/s", None, speed,
                   ("circle", "lemniscate")),
        Experiment("tilt", "tilt limit of the robust design", "deg", None, (),
                   ("circle",)),
    )


FULL = Grid(
    experiments=_axes(wind=(0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0),
                      mass=(0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0),
                      inertia=(0.5, 0.75, 1.0, 1.5, 2.0, 3.0),
                      force=(0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
                      torque=(0.0, 0.025, 0.05, 0.1, 0.15, 0.2),
                      rotor=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6),
                      delay=(0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 120.0,
                             150.0),
                      speed=(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
                      trajectories=SWEEP_TRAJECTORIES),
    trials=4, speed_trials=1, tilt_limits=(15.0, 25.0, 35.0, 45.0, 60.0))
"""The default protocol (see the study's docs for what it costs)."""

QUICK = Grid(
    experiments=_axes(wind=(0.0, 8.0), mass=(1.0, 2.0), inertia=(1.0, 2.0), force=(0.0, 4.0),
                      torque=(0.0, 0.1), rotor=(0.0, 0.6), delay=(0.0, 40.0),
                      speed=(3.0, 6.0), trajectories=("hover", "circle")),
    trials=1, speed_trials=1, tilt_limits=(25.0, 35.0))
"""``--quick``: two points per axis, hover and circle, one trial (what CI runs)."""

EXPERIMENTS = tuple(e.name for e in FULL.experiments)


def protocol_options() -> dict[str, Any]:
    """The protocol's constants, stored in every campaign's options (so that changing one
    changes the campaign's fingerprint)."""
    return {"protocol": 1, "duration": DURATION, "sim_dt": SIM_DT, "steady_from": STEADY_FROM,
            "error_bound": ERROR_BOUND, "motor_noise_std": MOTOR_NOISE_STD,
            "default_tilt_deg": DEFAULT_TILT_DEG, "speed_radius": SPEED_RADIUS,
            "speed_tilt_deg": SPEED_TILT_DEG}


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream ``name`` (a key of :data:`STREAMS`) of trial seed ``seed``."""
    if name not in STREAMS:
        raise ValueError(f"Parameter name must be one of {', '.join(STREAMS)}, got {name!r}")
    return np.random.default_rng(np.random.SeedSequence([int(seed), STREAMS[name]]))


@dataclass(frozen=True, eq=False)
class TrialSetup:
    """Everything a trial flies with (RotorPy's world, SI units).

    Attributes
    ----------
    reference : StressReference
    duration : float
        s.
    steady_from : float
        s.
    quad_params : dict
        The *flown* vehicle (mass and inertia scaled by the experiment).
    efficiency : ndarray, shape (4,)
        Per-rotor thrust and drag-torque factor.
    wind : GustyWind or None
    force, torque : Pulses or None
        World-frame force (N), body-frame torque (N m).
    delay_steps : int
        Simulator steps of command delay.
    tilt_deg : float
        Our designs' tilt limit in this trial, deg.
    motor_rng : numpy.random.Generator
        The motor-noise stream.
    """

    reference: StressReference
    duration: float
    steady_from: float
    quad_params: dict[str, Any]
    efficiency: Any
    wind: GustyWind | None
    force: Pulses | None
    torque: Pulses | None
    delay_steps: int
    tilt_deg: float
    motor_rng: np.random.Generator

    def disturbance(self, t: float) -> tuple[Any, Any]:
        """The external force and torque at ``t`` (s)."""
        return (np.zeros(3) if self.force is None else self.force(t),
                np.zeros(3) if self.torque is None else self.torque(t))


def _reference(name: str, experiment: str, intensity: float, seed: int) -> StressReference:
    if experiment == "speed":
        return RampedCurve(shape=name, radius=SPEED_RADIUS, speed=float(intensity),
                           ramp=max(1.0, float(intensity) / 2.0))
    if name == "hover":
        return Hover()
    if name == "circle":
        return BenchmarkCircle()
    if name == "random":
        rng = stream(seed, "reference")
        p, v, a = (tuple(float(x) for x in rng.uniform(-2.0, 2.0, 3)) for _ in range(3))
        return MinimumJerk(p, v, a, DURATION)  # type: ignore[arg-type]
    raise ValueError(f"Parameter trajectory must be hover, circle or random (or circle, "
                     f"lemniscate for speed), got {name!r}")


def trial_setup(cfg: Mapping[str, Any]) -> TrialSetup:
    """The set-up of the trial configuration ``cfg`` (:data:`TRIAL_KEYS`).

    Raises
    ------
    ValueError
        An unknown experiment, trajectory or a key missing; an intensity outside its range.
    """
    missing = [k for k in TRIAL_KEYS if k not in cfg]
    if missing:
        raise ValueError(f"Parameter cfg is missing keys {missing}")
    exp, x, seed = str(cfg["experiment"]), float(cfg["intensity"]), int(cfg["seed"])
    if exp not in (*EXPERIMENTS, "nominal"):
        raise ValueError(f"Parameter cfg['experiment'] must be one of nominal, "
                         f"{', '.join(EXPERIMENTS)}, got {exp!r}")
    if not math.isfinite(x):
        raise ValueError(f"Parameter cfg['intensity'] must be finite, got {x!r}")
    ref = _reference(str(cfg["trajectory"]), exp, x, seed)
    duration, steady = DURATION, STEADY_FROM
    if isinstance(ref, RampedCurve):
        duration = SIM_DT * math.ceil((ref.ramp + ref.lap_time) / SIM_DT - 1e-9)
        steady = ref.ramp
    mass = x if exp == "mass" else 1.0
    inertia = x if exp == "inertia" else 1.0
    qp = benchmark_quad_params(mass_scale=mass, inertia_scale=inertia)
    eff = np.ones(4)
    if exp == "rotor":
        if not 0.0 <= x < 1.0:
            raise ValueError(f"Parameter cfg['intensity'] (rotor efficiency loss) must be in "
                             f"[0, 1), got {x!r}")
        eff[int(stream(seed, "rotor").integers(0, 4))] = 1.0 - x
    wind = None
    if exp == "wind" and x > 0:
        rng = stream(seed, "wind")
        wind = GustyWind(x, horizontal_direction(rng), dt=SIM_DT,
                         seed=int(rng.integers(0, 2**63 - 1)))
    force = torque = None
    if exp in ("force", "torque") and x != 0:
        rng = stream(seed, "pulse")
        pulses = Pulses(x * sphere_direction(rng), toggle_times(rng))
        force, torque = (pulses, None) if exp == "force" else (None, pulses)
    delay = 0
    if exp == "delay":
        delay = round(x / (1000.0 * SIM_DT))
        if delay < 0 or abs(delay * 1000.0 * SIM_DT - x) > 1e-6:
            raise ValueError(f"Parameter cfg['intensity'] (delay) must be a non-negative "
                             f"multiple of {1000 * SIM_DT:g} ms, got {x!r}")
    tilt = x if exp == "tilt" else DEFAULT_TILT_DEG
    if not 0.0 < tilt < 90.0:
        raise ValueError(f"Parameter cfg['intensity'] (tilt limit) must be in (0, 90) deg, "
                         f"got {tilt!r}")
    return TrialSetup(ref, duration, steady, qp, eff, wind, force, torque, delay, tilt,
                      stream(seed, "motor"))

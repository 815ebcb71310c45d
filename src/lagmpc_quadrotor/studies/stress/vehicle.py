"""The stress protocol's vehicle: the benchmark's 0.826 kg X quadrotor.

AdaptiveQuadBench (arXiv 2510.03471) flies its own vehicle (``quad_param/quadrotor.py``), not
a RotorPy one. We fly the same vehicle, for three reasons: its baselines' gains were tuned by
the benchmark for it (we neither re-tune nor rescale the opponents); its disturbance scales
(force in N, torque in N m, motor noise in rad/s) are sized for it; and our realistic vehicle
(1.587 kg, 60 ms motors) is the one our designs were selected on, so the benchmark's vehicle
is the harder, unseen test for them. Our designs are told this vehicle (mass, inertia, arm,
``k_eta``, ``k_m``, rotor-speed limit, motor time constant) through
:func:`~lagmpc_quadrotor.rotorpy.params_from_quad_params` and designed on its hover
linearisation.

Values: J = diag(4.7, 5.0, 7.4) g m^2; arm 0.166 m with the rotors at 45 degrees;
``k_eta = 7.64e-6`` N/(rad/s)^2, ``k_m = 0.014 k_eta``; rotor speed 0-1000 rad/s (hover
515 rad/s, thrust/weight 3.8); ``tau_m = 5`` ms; rotor drag ``k_d = 1.19e-4``,
``k_z = 2.32e-4`` with RotorPy's aerodynamics on and no frame drag (the benchmark's frame-drag
keys are misspelt, so its frame drag is never active; we keep it off).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...rotorpy import params_from_quad_params
from ...vehicle.params import QuadrotorParams

__all__ = ["MOTOR_NOISE_STD", "benchmark_params", "benchmark_quad_params"]

MOTOR_NOISE_STD = 50.0
"""rad/s: the benchmark's motor noise, added to every rotor speed after every 10 ms step."""


def benchmark_quad_params(*, mass_scale: float = 1.0, inertia_scale: float = 1.0
                          ) -> dict[str, Any]:
    """RotorPy's ``quad_params`` of the benchmark vehicle, with mass and inertia scaled.

    Parameters
    ----------
    mass_scale, inertia_scale : float
        Factors on the mass and on the three moments of inertia (> 0).
    """
    for name, v in (("mass_scale", mass_scale), ("inertia_scale", inertia_scale)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"Parameter {name} must be > 0, got {v!r}")
    d, s = 0.166, math.sin(math.pi / 4)
    return {
        "mass": 0.826 * mass_scale,
        "Ixx": 0.0047 * inertia_scale, "Iyy": 0.005 * inertia_scale,
        "Izz": 0.0074 * inertia_scale, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_radius": 0.1,
        "rotor_pos": {"r1": d * np.array([s, s, 0.0]), "r2": d * np.array([s, -s, 0.0]),
                      "r3": d * np.array([-s, -s, 0.0]), "r4": d * np.array([-s, s, 0.0])},
        "rotor_directions": np.array([1.0, -1.0, 1.0, -1.0]),
        "rI": np.zeros(3),
        "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
        "k_eta": 7.64e-6, "k_m": 7.64e-6 * 0.014,
        "k_d": 1.19e-4, "k_z": 2.32e-4, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": 0.005,
        "rotor_speed_min": 0.0, "rotor_speed_max": 1000.0,
        "motor_noise_std": 0.0,
    }


def benchmark_params() -> QuadrotorParams:
    """The benchmark vehicle as our :class:`~lagmpc_quadrotor.vehicle.params.QuadrotorParams`
    (X frame, arm 0.166 m, rotor speeds in rpm): what our designs are told."""
    return params_from_quad_params(benchmark_quad_params(), frame="x")

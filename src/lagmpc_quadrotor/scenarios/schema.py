"""The configuration's defaults and the schema of every key (expected type and range)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from lagmpc.jit import HAVE_NUMBA

from ..vehicle.limits import InputLimitPolicy
from ..vehicle.params import FRAMES, QuadrotorParams

__all__ = ["DEFAULTS", "SCHEMA", "ConfigError"]


class ConfigError(ValueError):
    """An invalid scenario name, configuration key or value."""


_VEHICLE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(QuadrotorParams)}
_VEHICLE_MAX = 1e6
"""Upper bound of every vehicle number (SI units, rotor speed in rpm): squares and products
of the parameters then stay far from float overflow."""

DEFAULTS: dict[str, Any] = {
    "description": "",
    "duration": 100.0,
    "plant": "nonlinear",
    "trajectory": {"kind": "helix"},
    "controller": {
        "dt": 0.1,
        "a": 0.5,
        "N": 10,
        "Np": 100,
        "r_u": 0.1,
        "alpha": 1.0,
        "constraint_instants": 10,
        "preview": False,
        "output_weights": [1.0, 1.0, 1.0, 1.0],
        "solver": "hildreth",
        "max_sweeps": 200,
        "tol": 1e-8,
        "on_failure": "active-set",
        "kind": "laguerre",
        "backend": "compiled" if HAVE_NUMBA else "reference",
        "actuator_aware": False,
        "design_time_constant": -1.0,
        "delay_steps": 0,
    },
    "limits": {
        "tilt_deg": 0.0,
        "vz_max": 0.0,
        "z_min": 0.0,
        "z_max": 0.0,
        "penalty": 1e4,
        "quadratic_penalty": 1e2,
        "instants": 30,
        "tilt_cone_deg": 0.0,
        "tilt_cone_faces": 8,
        **{f.name: f.default for f in dataclasses.fields(InputLimitPolicy)},
    },
    "vehicle": dict(_VEHICLE_DEFAULTS),
    "simulation": {"substeps": 10, "external_force": [0.0, 0.0, 0.0],
                   "external_torque": [0.0, 0.0, 0.0], "delay_steps": 0, "seed": 0},
    "wind": {"velocity": [0.0, 0.0, 0.0], "gust_sigma": [0.0, 0.0, 0.0],
             "gust_length": [50.0, 50.0, 50.0], "drag_coefficient": 0.0, "seed": 0},
    "sensors": {"position_sigma": 0.0, "attitude_sigma_deg": 0.0, "rate_sigma_dps": 0.0,
                "rate_bias_dps": [0.0, 0.0, 0.0], "seed": 1},
    "estimator": {"kind": "none", "accel_sigma": 0.2, "angular_accel_sigma": 0.5,
                  "lag_sigma": 0.05, "input_disturbances": False,
                  "disturbance_sigma": [0.02, 0.002, 0.002, 0.002],
                  "rate_bias_states": False, "lag_states": "filter"},
    "mismatch": {"mass_scale": 1.0, "inertia_scale": 1.0},
    "metrics": {"transient": 20.0},
    "rotorpy": {"aero": False, "drag": [0.0, 0.0, 0.0], "rotor_drag": [0.0, 0.0],
                "wind": [0.0, 0.0, 0.0], "rtol": 1e-8, "atol": 1e-10,
                "linear_drag_axes": "xyz"},
}
"""Defaults of every key: the seed paper's Table 1-2 settings on the nonlinear plant.

``controller.backend`` is ``"compiled"`` (the numba step, :class:`lagmpc.CompiledMPC`: the
same ``Delta u`` as the reference to rounding, several times faster) when numba is installed
(the ``fast`` extra) and ``"reference"`` (:class:`lagmpc.LaguerreMPC`) otherwise;
``--set "controller.backend='reference'"`` chooses the reference step."""


def _num(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
         hi_open: bool = False, integer: bool = False) -> tuple[Callable[[Any], bool], str]:
    def ok(v: Any) -> bool:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return False
        if integer and not (isinstance(v, int) or float(v).is_integer()):
            return False
        if not math.isfinite(v):
            return False
        if lo is not None and (v <= lo if lo_open else v < lo):
            return False
        return not (hi is not None and (v >= hi if hi_open else v > hi))
    lo_s = "" if lo is None else f"{lo} {'<' if lo_open else '<='} "
    hi_s = "" if hi is None else f" {'<' if hi_open else '<='} {hi}"
    kind = "an integer" if integer else "a number"
    return ok, f"{kind} {lo_s}value{hi_s}".replace("  ", " ")


def _choice(*opts: str) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: v in opts), "one of " + ", ".join(map(repr, opts))


_BOOL = ((lambda v: isinstance(v, bool)), "true or false")
_VEC3 = ((lambda v: isinstance(v, list) and len(v) == 3 and all(
    isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v)),
    "a list of 3 finite numbers")
_STR = ((lambda v: isinstance(v, str)), "a string")

SCHEMA: dict[str, tuple[Callable[[Any], bool], str]] = {
    "description": _STR,
    "duration": _num(0, 3600, lo_open=True),
    "plant": _choice("linear", "nonlinear", "rotorpy"),
    "controller.dt": _num(0, 10, lo_open=True),
    "controller.a": _num(0, 1, hi_open=True),
    "controller.N": _num(1, 100, integer=True),
    "controller.Np": _num(1, 5000, integer=True),
    "controller.r_u": _num(0, None, lo_open=True),
    "controller.alpha": _num(1, 10),
    "controller.constraint_instants": _num(1, 5000, integer=True),
    "controller.preview": _BOOL,
    "controller.output_weights": (
        lambda v: isinstance(v, list) and len(v) == 4 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            and x >= 0 for x in v),
        "a list of 4 finite non-negative numbers (x, y, z, psi)"),
    "controller.solver": _choice("hildreth", "active-set"),
    "controller.max_sweeps": _num(1, 10**7, integer=True),
    "controller.tol": _num(0, 1, lo_open=True),
    "controller.on_failure": _choice("active-set", "hold", "clip", "raise"),
    "controller.kind": _choice("laguerre", "clipped", "lqr"),
    "controller.backend": _choice("reference", "compiled", "c", "pil"),
    "limits.tilt_deg": _num(0, 90, hi_open=True),
    "limits.vz_max": _num(0, None),
    "limits.z_min": _num(None, None),
    "limits.z_max": _num(None, None),
    "limits.penalty": _num(0, None, lo_open=True),
    "limits.quadratic_penalty": _num(0, None, lo_open=True),
    "limits.instants": _num(1, 5000, integer=True),
    "limits.rate_fraction": _num(0, None, lo_open=True),
    "limits.paper_yaw_rate_limit": _BOOL,
    "simulation.substeps": _num(1, 10000, integer=True),
    "simulation.external_force": (
        lambda v: isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v), "a list of 3 finite numbers (N, world NED frame)"),
    "simulation.external_torque": (
        lambda v: isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v), "a list of 3 finite numbers (N m, body FRD frame)"),
    "simulation.seed": _num(0, 2**63 - 1, integer=True),
    "metrics.transient": _num(0, None),
    # realistic flight: lag, delay, sensors, estimator, wind, mismatch
    "controller.actuator_aware": _BOOL,
    "controller.design_time_constant": (
        lambda v: _num(0, 10)[0](v) or v == -1,
        "a number 0 <= value <= 10 (s), or -1 for vehicle.motor_time_constant"),
    "controller.delay_steps": _num(0, 20, integer=True),
    "limits.tilt_cone_deg": _num(0, 90, hi_open=True),
    "limits.tilt_cone_faces": _num(3, 64, integer=True),
    "simulation.delay_steps": _num(0, 20, integer=True),
    "wind.velocity": _VEC3,
    "wind.gust_sigma": (
        lambda v: _VEC3[0](v) and all(x >= 0 for x in v),
        "a list of 3 numbers >= 0 (m/s)"),
    "wind.gust_length": (
        lambda v: _VEC3[0](v) and all(x > 0 for x in v),
        "a list of 3 numbers > 0 (m)"),
    "wind.drag_coefficient": _num(0, None),
    "wind.seed": _num(0, 2**32, integer=True),
    "sensors.position_sigma": _num(0, None),
    "sensors.attitude_sigma_deg": _num(0, None),
    "sensors.rate_sigma_dps": _num(0, None),
    "sensors.rate_bias_dps": _VEC3,
    "sensors.seed": _num(0, 2**32, integer=True),
    "estimator.kind": _choice("none", "kalman", "kalman-tv"),
    "estimator.accel_sigma": _num(0, None, lo_open=True),
    "estimator.angular_accel_sigma": _num(0, None, lo_open=True),
    "estimator.lag_sigma": _num(0, None, lo_open=True),
    "estimator.input_disturbances": _BOOL,
    "estimator.disturbance_sigma": (
        lambda v: isinstance(v, list) and len(v) == 4 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and x > 0 for x in v),
        "a list of 4 positive numbers (N, N m per sample)"),
    "estimator.rate_bias_states": _BOOL,
    "estimator.lag_states": _choice("filter", "plant"),
    "mismatch.mass_scale": _num(0.1, 10),
    "mismatch.inertia_scale": _num(0.1, 10),
    **{f"vehicle.{k}": (_BOOL if isinstance(v, bool) else _num(
        0, _VEHICLE_MAX, lo_open=k != "motor_time_constant"))
       for k, v in _VEHICLE_DEFAULTS.items() if k != "frame"},
    "vehicle.frame": _choice(*FRAMES),
    # plant = "rotorpy" (lagmpc_quadrotor.rotorpy.RotorPyPlant); ignored by other plants
    "rotorpy.aero": _BOOL,
    "rotorpy.drag": (
        lambda v: isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            and x >= 0 for x in v),
        "a list of 3 numbers >= 0: RotorPy's parasitic drag c_Dx, c_Dy, c_Dz, N/(m/s)^2"),
    "rotorpy.rotor_drag": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            and x >= 0 for x in v),
        "a list of 2 numbers >= 0: RotorPy's rotor drag k_d and induced inflow k_z, kg/rad"),
    "rotorpy.wind": (
        lambda v: isinstance(v, list) and len(v) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in v), "a list of 3 finite numbers (deprecated: must stay [0, 0, 0]; "
        "wind.velocity drives both plants)"),
    "rotorpy.linear_drag_axes": _choice("xyz", "xy"),
    "rotorpy.rtol": _num(0, 1, lo_open=True),
    "rotorpy.atol": _num(0, 1, lo_open=True),
}

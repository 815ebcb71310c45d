"""Scenario configuration: defaults, the schema of every key, loading and overriding.

A scenario is a TOML file shipped in ``lagmpc/quadrotor/scenarios/data/``; it overrides
:data:`DEFAULTS`, and a user's TOML file and ``KEY=VALUE`` settings override it in turn.
Unknown keys are rejected by name and invalid values name the key and the expected range.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from ..limits import InputLimitPolicy
from ..params import FRAMES, QuadrotorParams
from ..trajectories import make_trajectory

__all__ = [
    "DEFAULTS",
    "SCHEMA",
    "ConfigError",
    "apply_settings",
    "list_scenarios",
    "load_scenario",
    "validate",
]


class ConfigError(ValueError):
    """An invalid scenario name, configuration key or value."""


_VEHICLE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(QuadrotorParams)}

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
        "backend": "reference",
    },
    "limits": {
        "tilt_deg": 0.0,
        "vz_max": 0.0,
        "z_min": 0.0,
        "z_max": 0.0,
        "penalty": 1e4,
        "quadratic_penalty": 1e2,
        "instants": 30,
        **{f.name: f.default for f in dataclasses.fields(InputLimitPolicy)},
    },
    "vehicle": dict(_VEHICLE_DEFAULTS),
    "simulation": {"substeps": 10, "external_force": [0.0, 0.0, 0.0],
                   "external_torque": [0.0, 0.0, 0.0]},
    "metrics": {"transient": 20.0},
    "rotorpy": {"aero": False, "drag": [0.0, 0.0, 0.0], "rotor_drag": [0.0, 0.0],
                "wind": [0.0, 0.0, 0.0], "rtol": 1e-8, "atol": 1e-10},
}
"""Defaults of every key: the seed paper's Table 1-2 settings on the nonlinear plant."""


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
            isinstance(x, int | float) and not isinstance(x, bool) and x >= 0 for x in v),
        "a list of 4 non-negative numbers (x, y, z, psi)"),
    "controller.solver": _choice("hildreth", "active-set"),
    "controller.max_sweeps": _num(1, 10**7, integer=True),
    "controller.tol": _num(0, 1, lo_open=True),
    "controller.on_failure": _choice("active-set", "hold", "clip", "raise"),
    "controller.kind": _choice("laguerre", "clipped", "lqr"),
    "controller.backend": _choice("reference", "compiled", "c"),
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
    "metrics.transient": _num(0, None),
    **{f"vehicle.{k}": (_BOOL if isinstance(v, bool) else _num(0, None,
                                                               lo_open=k != "motor_time_constant"))
       for k, v in _VEHICLE_DEFAULTS.items() if k != "frame"},
    "vehicle.frame": _choice(*FRAMES),
    # plant = "rotorpy" (lagmpc.integrations.rotorpy.RotorPyPlant); ignored by other plants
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
            for x in v), "a list of 3 finite numbers: constant wind velocity, m/s, world NED"),
    "rotorpy.rtol": _num(0, 1, lo_open=True),
    "rotorpy.atol": _num(0, 1, lo_open=True),
}


def _scenario_dir() -> Any:
    return resources.files("lagmpc.quadrotor.scenarios") / "data"



def list_scenarios() -> dict[str, str]:
    """Shipped scenarios: name -> one-line description."""
    out = {}
    for entry in sorted(_scenario_dir().iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text())
            out[entry.name[:-5]] = str(data.get("description", ""))
    return out


def _merge(base: dict[str, Any], over: Mapping[str, Any], where: str) -> None:
    for k, v in over.items():
        path = f"{where}{k}"
        if k == "trajectory":
            if not isinstance(v, Mapping):
                raise ConfigError(f"Key {path!r} must be a table")
            base[k] = dict(v) if "kind" in v else {**base[k], **v}
            continue
        if k not in base:
            valid = ", ".join(sorted(f"{where}{x}" for x in base))
            raise ConfigError(f"Unknown configuration key {path!r}; valid keys: {valid}")
        if isinstance(base[k], dict):
            if not isinstance(v, Mapping):
                raise ConfigError(f"Key {path!r} must be a table")
            _merge(base[k], v, f"{path}.")
        else:
            base[k] = v


def load_scenario(name: str, *, config_file: str | Path | None = None,
                  settings: Iterable[str] = ()) -> dict[str, Any]:
    """The configuration of scenario ``name`` with a user file and ``KEY=VALUE`` overrides.

    Raises
    ------
    ConfigError
        Unknown scenario or key, unreadable file, invalid value.
    """
    names = list_scenarios()
    if name not in names:
        raise ConfigError(f"Unknown scenario {name!r}; valid: {', '.join(names)}")
    cfg = copy.deepcopy(DEFAULTS)
    shipped = tomllib.loads((_scenario_dir() / f"{name}.toml").read_text())
    _merge(cfg, shipped, "")
    if config_file is not None:
        path = Path(config_file)
        try:
            user = tomllib.loads(path.read_text())
        except OSError as exc:
            raise ConfigError(f"Cannot read config file {str(path)!r}: {exc.strerror}") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"Config file {str(path)!r} is not valid TOML: {exc}") from exc
        _merge(cfg, user, "")
    cfg = apply_settings(cfg, settings)
    cfg["name"] = name
    validate(cfg)
    return cfg


def apply_settings(cfg: dict[str, Any], settings: Iterable[str]) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` strings (VALUE parsed as TOML, else taken as a string)."""
    cfg = copy.deepcopy(cfg)
    for item in settings:
        if "=" not in item:
            raise ConfigError(f"Setting {item!r} must have the form KEY=VALUE")
        key, raw = (s.strip() for s in item.split("=", 1))
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        parts = key.split(".")
        nested: dict[str, Any] = value
        for p in reversed(parts):
            nested = {p: nested}
        _merge(cfg, nested, "")
    return cfg


def validate(cfg: Mapping[str, Any]) -> None:
    """Check every scalar key against :data:`SCHEMA`; build the trajectory to check it."""
    def walk(d: Mapping[str, Any], where: str) -> None:
        for k, v in d.items():
            path = f"{where}{k}"
            if path in ("name", "trajectory"):
                continue
            if isinstance(v, Mapping):
                walk(v, f"{path}.")
                continue
            ok, expected = SCHEMA[path]
            if not ok(v):
                raise ConfigError(f"Key {path!r} = {v!r} is invalid: expected {expected}")
    walk(cfg, "")
    lim = cfg["limits"]
    if (lim["z_min"] != 0 or lim["z_max"] != 0) and lim["z_min"] > lim["z_max"]:
        raise ConfigError(
            f"Key 'limits.z_min' = {lim['z_min']} is invalid: expected at most "
            f"limits.z_max = {lim['z_max']}")
    c = cfg["controller"]
    if c["constraint_instants"] > c["Np"]:
        raise ConfigError(
            f"Key 'controller.constraint_instants' = {c['constraint_instants']} is invalid: "
            f"expected at most controller.Np = {c['Np']}")
    if cfg["plant"] == "rotorpy":
        _validate_rotorpy(cfg)
    try:
        make_trajectory(cfg["trajectory"])
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"Key 'trajectory' is invalid: {exc}") from exc


def _validate_rotorpy(cfg: Mapping[str, Any]) -> None:
    """``plant = "rotorpy"``: RotorPy installed, a motor lag, no external force/torque."""
    import importlib.util

    if importlib.util.find_spec("rotorpy") is None:
        raise ConfigError("Key 'plant' = 'rotorpy' needs RotorPy: pip install 'lagmpc[rotorpy]'")
    if not cfg["vehicle"]["motor_time_constant"] > 0:
        raise ConfigError(
            "Key 'vehicle.motor_time_constant' = 0 is invalid with plant = 'rotorpy': RotorPy's "
            "motor model needs a lag > 0 (e.g. --set vehicle.motor_time_constant=0.005)")
    sim = cfg["simulation"]
    if any(sim["external_force"]) or any(sim["external_torque"]):
        raise ConfigError(
            "Keys 'simulation.external_force/torque' are not supported with plant = 'rotorpy'; "
            "use rotorpy.aero = true with rotorpy.wind")

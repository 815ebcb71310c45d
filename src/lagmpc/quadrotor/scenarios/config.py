"""Scenario configuration: defaults, the schema of every key, loading and overriding.

A scenario is a TOML file shipped in ``lagmpc/quadrotor/scenarios/data/``; it overrides
:data:`DEFAULTS`, and a user's TOML file and ``KEY=VALUE`` settings override it in turn.
Unknown keys are rejected by name and invalid values name the key and the expected range.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import stat
import tomllib
from collections.abc import Callable, Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ...laguerre import LaguerreBasis
from ..limits import InputLimitPolicy
from ..params import FRAMES, QuadrotorParams
from ..trajectories import make_trajectory

__all__ = [
    "DEFAULTS",
    "MAX_CONFIG_BYTES",
    "MAX_NESTING",
    "MEMORY_CAP_BYTES",
    "MIN_STEPS",
    "SCHEMA",
    "ConfigError",
    "apply_settings",
    "check_consistency",
    "estimate_memory",
    "list_scenarios",
    "load_scenario",
    "move_growth",
    "setting_keys",
    "validate",
]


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
        "backend": "reference",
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
    "simulation.seed": _num(0, 2**63 - 1, integer=True),
    "metrics.transient": _num(0, None),
    # realistic flight (issue 10)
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
        elif isinstance(v, Mapping):
            sub = ", ".join(f"{path}.{x}" for x in v)
            raise ConfigError(f"Key {path!r} is a value, not a table: {sub} does not exist; "
                              f"set {path}=VALUE")
        else:
            base[k] = v


def load_scenario(name: str, *, config_file: str | Path | None = None,
                  settings: Iterable[str] = (), ignored: str = "error") -> dict[str, Any]:
    """The configuration of scenario ``name`` with a user file and ``KEY=VALUE`` overrides.

    Parameters
    ----------
    name : str
        A shipped scenario (see :func:`list_scenarios`).
    config_file : path, optional
        A TOML file: a regular UTF-8 file of at most 1 MiB
        (:data:`~lagmpc.quadrotor.scenarios.config.MAX_CONFIG_BYTES`) and 16 levels of
        nesting (:data:`~lagmpc.quadrotor.scenarios.config.MAX_NESTING`).
    settings : iterable of str
        ``KEY=VALUE`` overrides applied after the file.
    ignored : {"error", "allow"}
        What to do with a key set in ``config_file`` or ``settings`` that the chosen
        ``controller.kind`` does not use (see
        :func:`~lagmpc.quadrotor.scenarios.config.check_consistency`): refuse it (default)
        or accept it (for callers such as ``lagmpc report`` that apply one set of settings
        to several kinds of controller).

    Raises
    ------
    ConfigError
        Unknown scenario or key, unreadable file, invalid value, inconsistent settings.
    """
    names = list_scenarios()
    if name not in names:
        raise ConfigError(f"Unknown scenario {name!r}; valid: {', '.join(names)}")
    cfg = copy.deepcopy(DEFAULTS)
    shipped = tomllib.loads((_scenario_dir() / f"{name}.toml").read_text())
    _merge(cfg, shipped, "")
    explicit: set[str] = set()
    if config_file is not None:
        path = Path(config_file)
        text = _read_config_file(path)
        try:
            user = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"Config file {str(path)!r} is not valid TOML: {exc}") from exc
        except RecursionError as exc:
            raise ConfigError(f"Config file {str(path)!r} is nested too deeply "
                              f"(at most {MAX_NESTING} levels)") from exc
        _check_depth(user, f"Config file {str(path)!r}")
        _merge(cfg, user, "")
        explicit |= set(_flat_keys(user))
    settings = tuple(settings)
    cfg = apply_settings(cfg, settings)
    explicit |= set(setting_keys(settings))
    cfg["name"] = name
    validate(cfg)
    check_consistency(cfg, explicit=frozenset(explicit), ignored=ignored)
    return cfg


def apply_settings(cfg: dict[str, Any], settings: Iterable[str]) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` strings (VALUE parsed as TOML, else taken as a string)."""
    cfg = copy.deepcopy(cfg)
    for item in settings:
        if not isinstance(item, str) or "=" not in item:
            raise ConfigError(f"Setting {item!r} must have the form KEY=VALUE")
        if len(item) > MAX_SETTING_CHARS:
            raise ConfigError(f"Setting {item[:40]!r}... is {len(item)} characters long; "
                              f"at most {MAX_SETTING_CHARS} are accepted")
        key, raw = (s.strip() for s in item.split("=", 1))
        if not key or any(not p for p in key.split(".")):
            raise ConfigError(f"Setting {item!r} has an empty key part; expected KEY=VALUE "
                              "with KEY like controller.N")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        except RecursionError as exc:
            raise ConfigError(f"Setting {key!r}: the value is nested too deeply") from exc
        _check_depth(value, f"Setting {key!r}")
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
            if path not in SCHEMA:
                raise ConfigError(f"Unknown configuration key {path!r}")
            ok, expected = SCHEMA[path]
            if not ok(v):
                raise ConfigError(f"Key {path!r} = {v!r} is invalid: expected {expected}")
    walk(cfg, "")
    _check_finite(cfg, "")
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
    est = cfg["estimator"]["kind"]
    sens = cfg["sensors"]
    if est != "none" and min(sens["position_sigma"], sens["attitude_sigma_deg"],
                             sens["rate_sigma_dps"]) <= 0:
        raise ConfigError(
            f"Key 'estimator.kind' = {est!r} needs positive sensors.position_sigma, "
            "sensors.attitude_sigma_deg and sensors.rate_sigma_dps")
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


# ---------------------------------------------------------------------------- hardening
# Limits on what a configuration may ask for, and the checks between settings done once when
# a scenario is loaded (issue 9). Each refusal says what to change.

MAX_CONFIG_BYTES = 1 << 20
"""Largest accepted ``--config`` file, bytes (1 MiB; the shipped scenarios are < 1 KiB)."""

MAX_NESTING = 16
"""Deepest accepted nesting of tables/arrays in a config file or a ``--set`` value."""

MAX_SETTING_CHARS = 10_000
"""Longest accepted ``KEY=VALUE`` setting, characters."""

MIN_STEPS = 10
"""Fewest control steps a run may have (``round(duration / controller.dt)``)."""

MEMORY_CAP_BYTES = 2 << 30
"""Largest memory estimate (:func:`estimate_memory`) a configuration may need: 2 GiB."""

MAX_MOVE_GROWTH = 1e5
"""Largest growth of the predicted move norms ``||alpha^m L(m)|| / ||L(0)||`` over the
constraint instants accepted with Hildreth's method (:func:`move_growth`).

Exponential weighting scales the constraint rows at instant ``m`` by ``alpha^m``; when they
span many decades Hildreth's coordinate ascent stalls. Measured on ``paper-circle`` (linear
plant, 5 s, Hildreth, tol 1e-8, 10 constraint instants): growth 4.8e4 at alpha = 3.5 gave
0/50 non-converged QPs, 1.6e5 at alpha = 4 gave 2/50, 1.2e6 at alpha = 5 gave 4/50, 6e8 at
alpha = 10 gave 37/50 (each through the exact fallback, ~200x slower). The active-set method
is not affected (0/50 at alpha = 10). The paper's cond(Omega) *falls* with alpha (4e13 at
alpha = 1, 9 at alpha = 10): the Hessian is not the problem, the constraint rows are.
Printed by ``python scripts/hardening_measurements.py alpha``."""

_N_STATES, _N_INPUTS, _N_OUTPUTS = 12, 4, 4  # hover model: states, inputs [u1..u4], [x y z psi]

_IGNORED_BY_KIND: dict[str, tuple[str, ...]] = {
    "lqr": ("controller.a", "controller.N", "controller.Np", "controller.alpha",
            "controller.constraint_instants", "controller.preview", "controller.solver",
            "controller.max_sweeps", "controller.tol", "controller.on_failure",
            "controller.backend", "limits.tilt_deg", "limits.vz_max", "limits.z_min",
            "limits.z_max", "limits.penalty", "limits.quadratic_penalty", "limits.instants"),
    "clipped": ("controller.constraint_instants", "controller.solver", "controller.max_sweeps",
                "controller.tol", "controller.on_failure", "controller.backend",
                "limits.tilt_deg", "limits.vz_max", "limits.z_min", "limits.z_max",
                "limits.penalty", "limits.quadratic_penalty", "limits.instants"),
}
"""Keys a controller kind does not use: the LQR baseline is the unconstrained infinite-horizon
design clipped to the input bounds, the clipped MPC is the unconstrained Laguerre MPC (no QP,
reference backend) clipped to them."""


def _read_config_file(path: Path) -> str:
    """A bounded, non-blocking read of a regular UTF-8 file of at most MAX_CONFIG_BYTES."""
    where = f"Cannot read config file {str(path)!r}"
    try:
        # O_NONBLOCK: opening a FIFO without a writer must not hang
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{where}: not a regular file (give a .toml file)")
        if st.st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{where}: {st.st_size} bytes; at most {MAX_CONFIG_BYTES} "
                              "bytes (1 MiB) are accepted")
        chunks, total = [], 0
        while total <= MAX_CONFIG_BYTES:
            b = os.read(fd, min(65536, MAX_CONFIG_BYTES + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror}") from exc
    finally:
        os.close(fd)
    if total > MAX_CONFIG_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_CONFIG_BYTES} bytes (1 MiB)")
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8"
                          ) from exc


def _check_depth(obj: Any, where: str, depth: int = 0) -> None:
    if depth > MAX_NESTING:
        raise ConfigError(f"{where} is nested too deeply (at most {MAX_NESTING} levels)")
    if isinstance(obj, Mapping):
        for v in obj.values():
            _check_depth(v, where, depth + 1)
    elif isinstance(obj, list):
        for v in obj:
            _check_depth(v, where, depth + 1)


def _flat_keys(d: Mapping[str, Any], where: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        if isinstance(v, Mapping) and f"{where}{k}" != "trajectory":
            out += _flat_keys(v, f"{where}{k}.")
        else:
            out.append(f"{where}{k}")
    return out


def setting_keys(settings: Iterable[str]) -> list[str]:
    """The keys of ``KEY=VALUE`` settings (stripped)."""
    return [s.split("=", 1)[0].strip() for s in settings if isinstance(s, str) and "=" in s]


def _check_finite(v: Any, path: str) -> None:
    """Reject NaN and infinite numbers anywhere in the configuration, naming the key."""
    if isinstance(v, Mapping):
        for k, x in v.items():
            _check_finite(x, f"{path}.{k}" if path else str(k))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_finite(x, f"{path}[{i}]")
    elif isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"Key {path!r} = {v!r} is invalid: expected a finite number")


def _rows(cfg: Mapping[str, Any]) -> tuple[int, int, int]:
    """Upper bounds of (constraint rows, slack variables, soft bounded quantities)."""
    c, lim = cfg["controller"], cfg["limits"]
    if c["kind"] != "laguerre":
        return 0, 0, 0
    n_q = 2 * (lim["tilt_deg"] > 0) + (lim["vz_max"] > 0) + (
        lim["z_min"] != 0 or lim["z_max"] != 0)
    rows = int(c["constraint_instants"]) * 4 * _N_INPUTS + 2 * n_q * int(lim["instants"]) + n_q
    return rows, n_q, n_q


def estimate_memory(cfg: Mapping[str, Any]) -> int:
    """Bytes the prediction, constraint, solver and simulation arrays of a validated
    configuration need (float64), an upper estimate: on two large designs (Np = 500, N = 20,
    300 constraint instants, a = 0.9; Np = 2000, N = 60) it was 1.9x and 1.6x the measured
    increase of peak RSS during :func:`~lagmpc.quadrotor.scenarios.build.build`
    (``python scripts/hardening_measurements.py memory``).

    Counted: ``W``, ``W_w``, ``Phi`` and the controller's preview copies
    (``6 Np n_eta n_x``), the stacked least-squares matrix and its QR factor
    (``2 (Np r + n_eta) n_eta``), the constraint rows (``n_rows (3 n_z + 2 n_p)``), the
    dense dual data of two solvers (``2 (2 n_rows^2 + 4 n_rows n_z)``), and the simulation
    history (``(K + 1 + Np)(1 + q) + (K + 1)(n + 3 q) + K (3 n_u + 4)``) with
    ``K = round(duration / dt)``.
    """
    c = cfg["controller"]
    n, m, q = _N_STATES, _N_INPUTS, _N_OUTPUTS
    n_x = n + q
    Np = int(c["Np"]) if c["kind"] != "lqr" else 1
    n_eta = m * int(c["N"]) if c["kind"] != "lqr" else 0
    r = q if float(c["alpha"]) == 1.0 else n_x
    rows, n_s, _ = _rows(cfg)
    n_z = n_eta + n_s
    n_p = 1 + m + 2 * n
    K = round(float(cfg["duration"]) / float(c["dt"]))
    floats = (6 * Np * n_eta * n_x + 2 * (Np * r + n_eta) * n_eta + 2 * Np * m * n_eta
              + rows * (3 * n_z + 2 * n_p) + 2 * (2 * rows * rows + 4 * rows * n_z)
              + (K + 1 + Np) * (1 + q) + (K + 1) * (n + 3 * q) + K * (3 * m + 4))
    if rows and (cfg["limits"]["tilt_deg"] > 0 or cfg["limits"]["vz_max"] > 0
                 or cfg["limits"]["z_min"] != 0 or cfg["limits"]["z_max"] != 0):
        floats += Np * n * (n_eta + 2 * n)  # Theta, A^j and their sums
    return 8 * floats


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB" if b >= 2**27 else f"{b / 2**20:.3g} MiB"


def move_growth(cfg: Mapping[str, Any]) -> float:
    """``max_m ||alpha^m L(m)|| / ||L(0)||`` over the constraint instants ``m`` (one input):
    how much the exponential weighting enlarges the latest constrained moves."""
    c = cfg["controller"]
    nc = int(c["constraint_instants"])
    G = LaguerreBasis.uniform(1, a=float(c["a"]), N=int(c["N"])).moves(nc)[:, 0, :]
    with np.errstate(over="ignore"):
        norms = np.linalg.norm(G, axis=1) * float(c["alpha"]) ** np.arange(nc)
    return float(norms.max() / norms[0])


def check_consistency(cfg: Mapping[str, Any], *, explicit: frozenset[str] | None = None,
                      ignored: str = "error") -> None:
    """Checks between settings of a schema-valid configuration, with what to change.

    * a run of at least :data:`MIN_STEPS` steps (``controller.dt`` fits ``duration``);
    * ``controller.Np >= controller.N`` (the horizon spans the basis) and the constraint
      instants (``controller.constraint_instants``, ``limits.instants``) within the horizon;
    * with Hildreth and ``alpha > 1``, the growth of the predicted moves at the constraint
      instants below :data:`MAX_MOVE_GROWTH` (exponential weighting ``alpha``);
    * the memory estimate (:func:`estimate_memory`) below :data:`MEMORY_CAP_BYTES`;
    * with ``explicit`` (the keys the user set) and ``ignored="error"``: no key that the
      chosen ``controller.kind`` does not use is set to a value other than its default.

    Raises
    ------
    ConfigError
    """
    if ignored not in ("error", "allow"):
        raise ValueError(f"Parameter ignored must be 'error' or 'allow', got {ignored!r}")
    c, lim = cfg["controller"], cfg["limits"]
    dt, duration = float(c["dt"]), float(cfg["duration"])
    K = round(duration / dt)
    if K < MIN_STEPS:
        raise ConfigError(
            f"Key 'duration' = {duration:g} s with controller.dt = {dt:g} s gives {K} control "
            f"step(s); at least {MIN_STEPS} are needed: raise duration to at least "
            f"{MIN_STEPS * dt:g} s or lower controller.dt")
    kind = c["kind"]
    if explicit is not None and ignored == "error" and kind in _IGNORED_BY_KIND:
        for key in _IGNORED_BY_KIND[kind]:
            if key not in explicit:
                continue
            sec, k = key.split(".")
            if cfg[sec][k] != DEFAULTS[sec][k]:
                raise ConfigError(
                    f"Key {key!r} = {cfg[sec][k]!r} is not used by controller.kind = {kind!r} "
                    f"and would be ignored: remove it or choose controller.kind = 'laguerre'")
    if kind != "lqr":
        Np, N = int(c["Np"]), int(c["N"])
        if Np < N:
            raise ConfigError(
                f"Key 'controller.Np' = {Np} is shorter than controller.N = {N} Laguerre terms "
                f"per input: the horizon must span the basis (Np >= N); raise controller.Np "
                f"or lower controller.N")
        if kind == "laguerre" and int(lim["instants"]) > Np and _rows(cfg)[2]:
            raise ConfigError(
                f"Key 'limits.instants' = {lim['instants']} is invalid: the state limits are "
                f"imposed at instants 1..limits.instants within the horizon, so expected at "
                f"most controller.Np = {Np}")
        if kind == "laguerre" and c["solver"] == "hildreth" and float(c["alpha"]) > 1:
            growth = move_growth(cfg)
            if growth > MAX_MOVE_GROWTH:
                raise ConfigError(
                    f"Key 'controller.alpha' = {c['alpha']:g} makes the predicted moves at the "
                    f"{c['constraint_instants']} constraint instants grow {growth:.2g}-fold "
                    f"(alpha^m; at most {MAX_MOVE_GROWTH:.0e} with Hildreth): most QPs "
                    f"would not converge. Lower controller.alpha or "
                    f"controller.constraint_instants, or use controller.solver = 'active-set'")
    need = estimate_memory(cfg)
    if need > MEMORY_CAP_BYTES:
        raise ConfigError(
            f"This configuration would need about {_gib(need)} of memory (Np = {c['Np']}, "
            f"N = {c['N']}, constraint instants {c['constraint_instants']}, limits.instants "
            f"{lim['instants']}, {K} simulation steps); the cap is {_gib(MEMORY_CAP_BYTES)}: "
            f"lower controller.Np, controller.N, the instants, or duration / controller.dt")

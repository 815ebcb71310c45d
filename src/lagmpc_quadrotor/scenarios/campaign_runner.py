"""The quadrotor side of :mod:`lagmpc.campaigns`: the run function, its metrics, and the
campaign specs behind ``lagmpc montecarlo`` and ``lagmpc sweep``.

Design reuse
------------
Designing the MPC (prediction matrices, Hessian factor, compiled buffers) costs more than
one 100 s flight, so each worker thread keeps a cache of controllers keyed by the *design part*
of a run's configuration: every key except :data:`RUN_ONLY` (trajectory, duration, plant kind,
simulation, metrics, rotorpy, wind, sensors, estimator, mismatch, description, name: the
plant, its disturbances and the per-run state estimator are built for every run). A key not
listed there is treated as design (safe: it can only cause extra designs, never a wrong
reuse). A cached controller is
``reset()`` before each run; the tests check that a reused controller gives the same record
as a fresh one.

What the controller knows (``options["design"]``)
-------------------------------------------------
- ``"nominal"`` (default): the controller is designed for the scenario's nominal vehicle
  (``vehicle.*`` of the base configuration) while the plant flies the run's vehicle, so a drawn
  ``vehicle.mass`` is a model mismatch; drawn ``controller.*`` and ``limits.*`` keys are design.
- ``"run"``: the controller is designed for the run's own configuration, exactly what
  ``lagmpc simulate`` does with the same settings.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import threading
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from lagmpc.campaigns import CampaignSpec

from ..vehicle.linearize import State

__all__ = ["DESIGN_MODES", "ERROR_METRIC", "RUNNER", "RUN_ONLY", "SEED_KEY", "STEP_TIME",
           "clear_design_cache", "design_config", "fresh_record", "make_spec", "record_of",
           "run_record", "warm_up"]

RUNNER = "lagmpc_quadrotor.scenarios.campaign_runner:run_record"
SEED_KEY = "simulation.seed"
RUN_ONLY = ("name", "description", "duration", "plant", "trajectory", "simulation", "metrics",
            "rotorpy", "wind", "sensors", "estimator", "mismatch")
"""Top-level configuration sections that do not change the controller's design."""
DESIGN_MODES = ("nominal", "run")
ERROR_METRIC = "rmse_xyz"
"""The tracking error of sweeps and the Pareto figure: ``sqrt(rmse_x^2 + rmse_y^2 + rmse_z^2)``
after the transient, m."""
STEP_TIME = "time.step_median_us"
"""The per-run median controller step time, us (a wall-clock measurement)."""

_LOCAL = threading.local()
"""Per-thread controller caches: a controller holds its step's state, so two threads of one
Dask worker (``--nthreads > 1``) must not share one."""
_CACHE_MAX = 64


def _cache() -> dict[str, Any]:
    c = getattr(_LOCAL, "cache", None)
    if c is None:
        c = _LOCAL.cache = {}
    return c


def design_config(cfg: Mapping[str, Any], base: Mapping[str, Any], mode: str
                  ) -> dict[str, Any]:
    """The configuration the controller is designed from (see the module docstring)."""
    if mode not in DESIGN_MODES:
        raise ValueError(f"Parameter design must be one of {DESIGN_MODES}, got {mode!r}")
    d = copy.deepcopy(dict(cfg))
    if mode == "nominal":
        d["vehicle"] = copy.deepcopy(dict(base["vehicle"]))
    return d


def _design_key(d: Mapping[str, Any]) -> str:
    return json.dumps({k: v for k, v in d.items() if k not in RUN_ONLY}, sort_keys=True,
                      allow_nan=True)


def _controller(dcfg: Mapping[str, Any]) -> tuple[Any, float]:
    """The cached controller of a design configuration and the time spent designing it."""
    from .build import build

    key = _design_key(dcfg)
    cache = _cache()
    ctrl = cache.get(key)
    if ctrl is not None:
        return ctrl, 0.0
    t0 = time.perf_counter()
    ctrl = build(dcfg)[0]
    if len(cache) >= _CACHE_MAX:
        cache.pop(next(iter(cache)))
    cache[key] = ctrl
    return ctrl, time.perf_counter() - t0


def clear_design_cache() -> None:
    """Forget this thread's cached controllers (the next run of each design designs again)."""
    _cache().clear()


def record_of(res: Any) -> dict[str, Any]:
    """The campaign metrics of a finished :class:`~.scenarios.ScenarioRun`.

    Columns: ``status`` (``completed``/``diverged``/``non_finite``), ``completed``,
    ``message``; ``rmse_x``, ``rmse_y``, ``rmse_z`` (m, after ``metrics.transient``) and
    ``rmse_xyz`` (their root sum of squares); ``max_tilt_deg``, the largest true tilt
    ``acos(cos(phi) cos(theta))`` (angle between body z and the vertical, degrees);
    ``max_violation`` (largest excess of an input or input-rate bound of the controller,
    input units); ``qp_nonconverged``, ``fallbacks``, ``saturated_steps``, ``n_steps``;
    ``max_slack``; and the wall-clock ``time.step_median_us`` / ``time.step_p99_us``. A metric
    the run could not give (the steady-state errors of a run that stopped before its transient
    ended) is NaN in the record.
    """
    m = res.metrics

    def num(v: Any) -> float:
        return math.nan if v is None else float(v)

    S = res.result.states
    tilt = np.arccos(np.clip(np.cos(S[:, State.PHI]) * np.cos(S[:, State.THETA]), -1.0, 1.0))
    rx, ry, rz = (num(v) for v in (m.rmse_steady or (None, None, None)))
    return {
        "status": res.result.exit_status.value,
        "completed": bool(res.result.success),
        "message": res.result.message,
        "rmse_x": rx, "rmse_y": ry, "rmse_z": rz,
        "rmse_xyz": math.sqrt(rx * rx + ry * ry + rz * rz),
        "max_tilt_deg": float(np.rad2deg(tilt.max())),
        "max_violation": float(m.max_violation),
        "qp_nonconverged": int(m.qp_nonconverged),
        "fallbacks": int(m.fallbacks),
        "saturated_steps": int(m.saturated_steps),
        "max_slack": float(m.max_slack),
        "n_steps": int(m.n_steps),
        "time.step_median_us": num(m.solve_time_median_us),
        "time.step_p99_us": num(m.solve_time_p99_us),
    }


def run_record(cfg: dict[str, Any], base: Mapping[str, Any], options: Mapping[str, Any]
               ) -> dict[str, Any]:
    """The campaign runner: validate ``cfg``, design (or reuse) the controller, fly, measure.

    An invalid drawn configuration (say a negative mass from a normal distribution) is a
    record with ``status = 'invalid'`` and the validation message, not an error.
    """
    from .build import run, scenario_input_bounds
    from .config import ConfigError, validate

    try:
        validate(cfg)
        dcfg = design_config(cfg, base, str(options.get("design", "nominal")))
        validate(dcfg)
    except ConfigError as exc:
        return {"status": "invalid", "completed": False, "message": str(exc)}
    ctrl, t_design = _controller(dcfg)
    res = run(cfg, controller=ctrl, bounds=scenario_input_bounds(dcfg))
    rec = record_of(res)
    rec["time.design_s"] = t_design
    return rec


def fresh_record(cfg: dict[str, Any], base: Mapping[str, Any], options: Mapping[str, Any]
                 ) -> dict[str, Any]:
    """As :func:`run_record` but with a freshly designed controller (no cache): what
    ``lagmpc simulate --run-seed`` reports, to check a campaign record independently."""
    from .build import build, run, scenario_input_bounds
    from .config import validate

    validate(cfg)
    dcfg = design_config(cfg, base, str(options.get("design", "nominal")))
    ctrl = build(dcfg)[0]
    return record_of(run(cfg, controller=ctrl, bounds=scenario_input_bounds(dcfg)))


def warm_up(spec: CampaignSpec) -> None:
    """Fly the first run's configuration of ``spec`` for ``consistency.MIN_STEPS``
    steps and discard it: numba compiles (or loads from its cache) the kernels of such a run
    here, once, instead of in every worker at the same time. A configuration that cannot be
    built or flown is left to the campaign, which records it per run."""
    from lagmpc.control.types import QPFailureError

    from .build import run
    from .consistency import MIN_STEPS

    cfg = copy.deepcopy(spec.run_config(0)[2])
    cfg["duration"] = MIN_STEPS * float(cfg["controller"]["dt"])
    with contextlib.suppress(ValueError, QPFailureError):  # ConfigError is a ValueError
        run(cfg)


def make_spec(kind: str, base: Mapping[str, Any], *, seed: int, replicates: int,
              distributions: list[tuple[str, str]], points: list[dict[str, Any]] | None = None,
              design: str = "nominal") -> CampaignSpec:
    """A :class:`~lagmpc.campaigns.CampaignSpec` running :func:`run_record` on ``base``."""
    if design not in DESIGN_MODES:
        raise ValueError(f"Parameter design must be one of {DESIGN_MODES}, got {design!r}")
    return CampaignSpec(kind=kind, base=dict(base), runner=RUNNER, seed=int(seed),
                        replicates=int(replicates), distributions=tuple(distributions),
                        points=tuple(points or [{}]), seed_key=SEED_KEY,
                        options={"design": design})

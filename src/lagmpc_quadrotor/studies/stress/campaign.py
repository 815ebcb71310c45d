"""The stress protocol as campaigns (:mod:`lagmpc.campaigns`: seeded, resumable, Dask or a
process pool, Parquet or JSON Lines records).

Three campaigns, each in its own directory under the campaign folder:

* ``sweeps`` -- every experiment but ``speed`` at every intensity, on hover, circle and random,
  for every controller, ``trials`` seeded trials per point; the nominal trial once per
  trajectory and controller (experiment ``nominal``); the robust design's tilt limits on the
  circle (experiment ``tilt``);
* ``speed`` -- the speed sweep (ramped circle and lemniscate), ``speed_trials`` per point, the
  robust design also with its tilt limit raised to ``SPEED_TILT_DEG``;
* ``tilt-peak`` -- after ``sweeps``: the robust design with its tilt limit set to the peak tilt
  the best baseline reached on the circle from rest (:func:`tilt_peak_spec`).

Points are ordered controller first, so that the runs of one controller are consecutive and
each worker designs each of our controllers once. Run ``i`` is replicate ``i mod M`` of point
``i // M`` and gets the campaign's run seed of its replicate (the same at every point: common
random numbers); ``CampaignSpec.run_config(i)`` rebuilds its configuration alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lagmpc.campaigns import CampaignSpec, ExecutionReport, load_record_list, run_campaign

from .controllers import CONTROLLERS, ROBUST
from .protocol import SPEED_TILT_DEG, Grid, protocol_options

__all__ = ["BASE", "RUNNER", "CampaignRun", "make_specs", "run_specs", "tilt_peak_spec"]

RUNNER = "lagmpc_quadrotor.studies.stress.trial:run_record"
"""The campaign runner (:func:`~lagmpc_quadrotor.studies.stress.trial.run_record`; imported
by the workers only, so that planning a campaign needs no RotorPy)."""

BASE: dict[str, Any] = {"experiment": "nominal", "intensity": 0.0, "trajectory": "hover",
                        "controller": "se3", "seed": 0}
"""The base configuration every point overrides (``seed`` receives the run seed)."""


def _spec(points: list[dict[str, Any]], replicates: int, seed: int) -> CampaignSpec:
    return CampaignSpec(kind="sweep", base=dict(BASE), runner=RUNNER, seed=int(seed),
                        replicates=int(replicates), points=tuple(points), seed_key="seed",
                        options=protocol_options())


def make_specs(grid: Grid, *, controllers: Sequence[str] = CONTROLLERS,
               experiments: Sequence[str] | None = None, seed: int = 0
               ) -> dict[str, CampaignSpec]:
    """The ``sweeps`` and ``speed`` campaigns of ``grid`` (either absent when empty).

    Parameters
    ----------
    grid : Grid
    controllers : sequence of str
        Subset of :data:`~.controllers.CONTROLLERS`.
    experiments : sequence of str, optional
        Subset of the grid's experiment names (default all).
    seed : int
        Campaign seed.
    """
    bad = [c for c in controllers if c not in CONTROLLERS]  # (variants come with ROBUST)
    if bad:
        raise ValueError(f"Parameter controllers has {bad}; valid: {', '.join(CONTROLLERS)}")
    names = [e.name for e in grid.experiments]
    chosen = names if experiments is None else list(experiments)
    bad = [e for e in chosen if e not in names]
    if bad:
        raise ValueError(f"Parameter experiments has {bad}; valid: {', '.join(names)}")
    sweeps: list[dict[str, Any]] = []
    speed: list[dict[str, Any]] = []
    for c in controllers:
        trajs: list[str] = []
        own: list[dict[str, Any]] = []
        for exp in grid.experiments:
            if exp.name not in chosen or exp.name in ("speed", "tilt"):
                continue
            trajs.extend(tr for tr in exp.trajectories if tr not in trajs)
            own.extend({"experiment": exp.name, "intensity": float(x), "trajectory": tr,
                        "controller": c}
                       for tr in exp.trajectories for x in exp.intensities if x != exp.nominal)
        sweeps.extend({"experiment": "nominal", "intensity": 0.0, "trajectory": tr,
                       "controller": c} for tr in trajs)
        sweeps.extend(own)
        if "tilt" in chosen and c == ROBUST:
            sweeps.extend({"experiment": "tilt", "intensity": float(x), "trajectory": "circle",
                           "controller": c} for x in grid.tilt_limits)
        if "speed" in chosen:
            exp = grid.experiment("speed")
            names = [c, f"{c}@{SPEED_TILT_DEG:g}"] if c == ROBUST else [c]
            speed.extend({"experiment": "speed", "intensity": float(x), "trajectory": tr,
                          "controller": n}
                         for n in names for tr in exp.trajectories for x in exp.intensities)
    out = {}
    if sweeps:
        out["sweeps"] = _spec(sweeps, grid.trials, seed)
    if speed:
        out["speed"] = _spec(speed, grid.speed_trials, seed)
    return out


def tilt_peak_spec(tilt_deg: float, grid: Grid, *, seed: int = 0) -> CampaignSpec:
    """The ``tilt-peak`` campaign: the robust design on the circle with this tilt limit."""
    return _spec([{"experiment": "tilt", "intensity": round(float(tilt_deg), 1),
                   "trajectory": "circle", "controller": ROBUST}], grid.trials, seed)


@dataclass(frozen=True)
class CampaignRun:
    """One campaign's records and what running it did.

    Attributes
    ----------
    name : str
    spec : CampaignSpec
    records : list of dict
    report : ExecutionReport
    """

    name: str
    spec: CampaignSpec
    records: list[dict[str, Any]]
    report: ExecutionReport


def run_specs(specs: dict[str, CampaignSpec], folder: str | Path, *, executor: str = "auto",
              workers: int | None = None, scheduler: str | None = None, quiet: bool = False,
              log: Callable[[str], None] | None = None) -> dict[str, CampaignRun]:
    """Run (or resume) each campaign into ``folder/<name>`` and load its records."""
    out = {}
    for name, spec in specs.items():
        if log is not None:
            log(f"stress: campaign {name!r}, {spec.n_runs} trials")
        rep = run_campaign(spec, Path(folder) / name, executor=executor, workers=workers,
                           scheduler=scheduler, quiet=quiet, log=log)
        out[name] = CampaignRun(name, spec, load_record_list(rep.out), rep)
    return out

"""``lagmpc stress``: options in, the stress results folder out
(:mod:`lagmpc_quadrotor.studies.base`)."""

from __future__ import annotations

import argparse
import functools
import json
import math
import time
from pathlib import Path
from typing import Any

from ..base import Progress, Published, Results, Study
from .campaign import CampaignRun, make_specs, run_specs, tilt_peak_spec
from .controllers import BASELINES, CONTROLLERS, LABELS, ROBUST
from .headline import headline_markdown
from .protocol import (
    DEFAULT_TILT_DEG,
    DURATION,
    ERROR_BOUND,
    EXPERIMENTS,
    FULL,
    QUICK,
    SIM_DT,
    STEADY_FROM,
    Grid,
)
from .summary import Points, point_stats
from .tables import INFORMATION, detail_markdown, json_ready, matrix_markdown, targets_markdown
from .targets import evaluate, startup
from .vehicle import MOTOR_NOISE_STD

__all__ = ["EXECUTIONS", "STUDY", "executions", "rerun", "run_stress", "stress_results"]


def _grid(args: argparse.Namespace) -> Grid:
    g = QUICK if args.quick else FULL
    return Grid(g.experiments, args.trials or g.trials, args.speed_trials or g.speed_trials,
                g.tilt_limits)


def _folder(args: argparse.Namespace) -> Path:
    return Path(args.campaign_dir) if args.campaign_dir else Path(args.out) / "campaign"


EXECUTIONS = "executions.jsonl"
"""The campaign folder's log of the runs that flew its trials (one JSON line per run)."""


def _machine() -> str:
    import os
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")),
                       cpu)
    except OSError:
        pass
    return f"{os.cpu_count()} CPUs ({cpu}), Python {platform.python_version()}"


def executions(folder: str | Path) -> list[dict[str, Any]]:
    """The runs logged in a campaign folder (:data:`EXECUTIONS`)."""
    path = Path(folder) / EXECUTIONS
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def run_stress(grid: Grid, folder: str | Path, *, controllers: tuple[str, ...] = CONTROLLERS,
               experiments: tuple[str, ...] | None = None, seed: int = 0,
               executor: str = "auto", workers: int | None = None, scheduler: str | None = None,
               quiet: bool = False, log: Any = None) -> tuple[Points, dict[str, CampaignRun],
                                                              float]:
    """Run (or resume) the protocol's campaigns; then the robust design at the best
    baseline's peak tilt. Returns the points, the campaigns and the wall time (s); a run that
    flew trials is logged in the folder (:func:`executions`)."""
    t0 = time.perf_counter()
    kw = {"executor": executor, "workers": workers, "scheduler": scheduler, "quiet": quiet,
          "log": log}
    runs = run_specs(make_specs(grid, controllers=controllers, experiments=experiments,
                                seed=seed), folder, **kw)
    records = [r for c in runs.values() for r in c.records]
    points = Points(point_stats(records), grid)
    s = startup(points, DEFAULT_TILT_DEG)
    tilt = experiments is None or "tilt" in experiments
    if tilt and ROBUST in controllers and s["best"] is not None:
        peak = round(float(s["baselines"][s["best"]]["peak_tilt_deg"]), 1)
        if peak not in s["ours"] and 0 < peak < 90:
            runs.update(run_specs({"tilt-peak": tilt_peak_spec(peak, grid, seed=seed)}, folder,
                                  **kw))
            records = [r for c in runs.values() for r in c.records]
            points = Points(point_stats(records), grid)
    wall = time.perf_counter() - t0
    ran = sum(c.report.ran for c in runs.values())
    if ran:
        rep = next(iter(runs.values())).report
        entry = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "ran": ran, "wall_s": wall,
                 "executor": rep.executor, "workers": rep.workers, "machine": _machine()}
        with open(Path(folder) / EXECUTIONS, "a") as fh:
            fh.write(json.dumps(entry) + "\n")
    return points, runs, wall


def _runtime(runs: dict[str, CampaignRun], log: list[dict[str, Any]]) -> str:
    trials = sum(len(c.records) for c in runs.values())
    compute = sum(float(r.get("time.wall_s", 0.0)) for c in runs.values() for r in c.records)
    if not log:
        return f"{trials} trials ({compute / 60:.1f} min of trial time)."
    wall = sum(float(e["wall_s"]) for e in log)
    how = "; ".join(sorted({f"{e['executor']}, {e['workers']} workers on {e['machine']}"
                            for e in log}))
    return (f"{trials} trials flown in {wall / 60:.1f} min of wall time over {len(log)} "
            f"run(s) ({compute / 60:.1f} min of trial time; {how}).")


def _protocol_markdown(grid: Grid, runs: dict[str, CampaignRun], log: list[dict[str, Any]]
                       ) -> str:
    return (
        f"Vehicle: the benchmark's 0.826 kg X quadrotor in RotorPy 3.0.0 (rotor drag on, motor "
        f"noise N(0, {MOTOR_NOISE_STD:g} rad/s) on the rotor speeds every step). Every trial "
        f"starts at rest at the origin with the rotors stopped; {DURATION:g} s at "
        f"{1 / SIM_DT:g} Hz (the speed sweep: its ramp and one lap). Success: no flip, no "
        f"RotorPy safety exit, and a position error within {ERROR_BOUND:g} m for "
        f"t ≥ {STEADY_FROM:g} s (the speed sweep: after its ramp). RMSE whole: every sample, "
        f"the start-up included; steady: t ≥ {STEADY_FROM:g} s; both averaged over the "
        f"successful trials. {INFORMATION} Our designs' tilt limit: {DEFAULT_TILT_DEG:g}° "
        f"(roll, pitch and the tilt cone) unless stated. {grid.trials} seeded trials per point "
        f"({grid.speed_trials} in the speed sweep). {_runtime(runs, log)}\n")


def stress_results(points: Points, runs: dict[str, CampaignRun], wall: float, *,
                   grid: Grid, log: list[dict[str, Any]] | None = None) -> Results:
    """The results folder: ``stress.md`` (the matrices), ``detail.md`` (every score per
    point), ``targets.md``, ``headline.md`` (the README's table), ``stress.json`` and the
    figures."""
    checks = evaluate(points, own_limit=DEFAULT_TILT_DEG)
    have = {k[0] for k in points.stats}
    log = [] if log is None else log
    parts = ["# Stress-tested flight\n", _protocol_markdown(grid, runs, log),
             "\n## Targets\n", targets_markdown(checks),
             "\nCells: successful / trials · mean steady RMSE of the successful trials [cm]; "
             f"**bold**: {LABELS[ROBUST]}.\n"]
    details = ["# Every point\n", "Means over the successful trials; failures: the reasons "
               "of the others.\n"]
    figures: dict[str, Any] = {}
    from .figures import experiment_figure, startup_figure

    for exp in grid.experiments:
        if exp.name not in have:
            continue
        parts.append(f"\n## {exp.name}: {exp.label}\n")
        details.append(f"\n## {exp.name}\n")
        for tr in exp.trajectories:
            m = matrix_markdown(points, exp.name, tr)
            if m:
                parts.append("\n" + m)
        details.append("\n" + detail_markdown(points, exp.name))
        if exp.name != "tilt":
            figures[f"stress_{exp.name}.png"] = functools.partial(experiment_figure, points,
                                                                  exp.name)
    if "nominal" in have:
        figures["stress_startup.png"] = functools.partial(startup_figure, points,
                                                          DEFAULT_TILT_DEG)
    execution = {name: {"trials": c.report.n_runs, "ran": c.report.ran,
                        "resumed": c.report.skipped, "wall_s": c.report.wall_s,
                        "executor": c.report.executor, "workers": c.report.workers,
                        "batch_size": c.report.batch_size, "seed": c.spec.seed}
                 for name, c in runs.items()}
    data = {"protocol": {"duration_s": DURATION, "sim_dt_s": SIM_DT, "steady_from_s": STEADY_FROM,
                         "error_bound_m": ERROR_BOUND, "motor_noise_std_rad_s": MOTOR_NOISE_STD,
                         "default_tilt_deg": DEFAULT_TILT_DEG, "trials": grid.trials,
                         "speed_trials": grid.speed_trials, "information": INFORMATION},
            "execution": {"wall_s": wall, "campaigns": execution, "runs": log},
            "targets": [{"name": t.name, "met": t.met, "summary": t.summary,
                         "details": t.details} for t in checks],
            "points": [p.to_dict() for p in points.stats.values()]}
    errors = [f"{k}: {p.errors} runner errors" for k, p in points.stats.items() if p.errors]
    text = targets_markdown(checks) + "\n" + headline_markdown(points)
    return Results(text=text, files={
        "stress.md": "".join(parts), "detail.md": "".join(details),
        "targets.md": targets_markdown(checks), "headline.md": headline_markdown(points),
        "stress.json": json.dumps(json_ready(data), indent=1, allow_nan=False) + "\n"},
        figures=figures, failed=tuple(errors))


def rerun(folder: str | Path, which: str) -> tuple[bool, dict[str, Any]]:
    """Re-fly run ``NAME:RUN`` of the campaign folder alone from its configuration; whether
    its scores equal the recorded ones, and both."""
    from lagmpc.campaigns import CampaignSpec, load_record_list, read_manifest

    from .trial import run_record

    name, _, idx = which.partition(":")
    spec = CampaignSpec.from_dict(read_manifest(Path(folder) / name)["spec"])
    run = int(idx)
    rseed, _, cfg = spec.run_config(run)
    fresh = run_record(cfg, spec.base, spec.options)
    stored = next((r for r in load_record_list(Path(folder) / name) if int(r["run"]) == run),
                  None)
    same = stored is not None and all(
        (isinstance(v, float) and math.isnan(v) and isinstance(stored.get(k), float)
         and math.isnan(stored[k])) or stored.get(k) == v
        for k, v in fresh.items() if not k.startswith("time."))
    return same, {"run": which, "seed": rseed, "config": cfg, "stored": stored,
                  "rerun": fresh, "identical": same}


def _check(args: argparse.Namespace) -> None:
    from ...scenarios import ConfigError

    try:
        import rotorpy  # noqa: F401
    except ImportError as exc:
        raise ConfigError("stress needs RotorPy: pip install 'lagmpc[rotorpy]'") from exc
    for name, v in (("--trials", args.trials), ("--speed-trials", args.speed_trials)):
        if v is not None and v < 1:
            raise ConfigError(f"{name} must be a positive integer, got {v}")
    bad = [c for c in args.controller if c not in CONTROLLERS]
    if bad:
        raise ConfigError(f"--controller {bad[0]!r} is unknown; valid: {', '.join(CONTROLLERS)}")
    bad = [e for e in args.experiment if e not in EXPERIMENTS]
    if bad:
        raise ConfigError(f"--experiment {bad[0]!r} is unknown; valid: {', '.join(EXPERIMENTS)}")
    if args.rerun is not None:
        name, sep, idx = args.rerun.partition(":")
        if not sep or not idx.isdigit() or name not in ("sweeps", "speed", "tilt-peak"):
            raise ConfigError(f"--rerun must be NAME:RUN with NAME sweeps, speed or tilt-peak, "
                              f"got {args.rerun!r}")
        if not (_folder(args) / name / "manifest.json").exists():
            raise ConfigError(f"--rerun {args.rerun}: no campaign {name!r} in {_folder(args)}")


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    from lagmpc.campaigns import CampaignDirError

    from ...scenarios import ConfigError

    if args.rerun is not None:
        same, out = rerun(_folder(args), args.rerun)
        return Results(text=json.dumps(json_ready(out), indent=1, default=str),
                       failed=() if same else (f"{args.rerun} differs from its record",))
    grid = _grid(args)
    try:
        points, runs, wall = run_stress(
            grid, _folder(args), controllers=tuple(args.controller) or CONTROLLERS,
            experiments=tuple(args.experiment) or None, seed=args.seed, executor=args.executor,
            workers=args.workers, scheduler=args.scheduler, quiet=args.quiet,
            log=progress.message)
    except (CampaignDirError, ValueError, ImportError) as exc:
        raise ConfigError(str(exc)) from exc
    return stress_results(points, runs, wall, grid=grid, log=executions(_folder(args)))


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results/stress", metavar="DIR",
                   help="results folder (default: results/stress)")
    p.add_argument("--campaign-dir", default=None, metavar="DIR",
                   help="where the trial records go, resumable (default: OUT/campaign)")
    p.add_argument("--quick", action="store_true",
                   help="two points per axis, hover and circle, one trial (the CI variant)")
    p.add_argument("--trials", type=int, default=None,
                   help=f"seeded trials per point (default {FULL.trials}; --quick "
                        f"{QUICK.trials})")
    p.add_argument("--speed-trials", type=int, default=None,
                   help=f"trials per speed-sweep point (default {FULL.speed_trials})")
    p.add_argument("--controller", action="append", default=[], metavar="NAME",
                   help=f"only this controller (repeatable): {', '.join(CONTROLLERS)}")
    p.add_argument("--experiment", action="append", default=[], metavar="NAME",
                   help=f"only this experiment (repeatable): {', '.join(EXPERIMENTS)}")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--executor", choices=("auto", "serial", "processes", "dask"),
                   default="auto", help="where trials run (default: Dask when installed)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the CPU count)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--rerun", default=None, metavar="NAME:RUN",
                   help="instead: re-fly one recorded trial alone (sweeps:123) and compare")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress messages")


STUDY = Study(
    name="stress", help="disturbance sweeps, delay margin and speed sweep against baselines",
    description="Fly the benchmark vehicle in RotorPy from rest with the rotors stopped under "
                "wind, mass, inertia, force, torque, rotor-loss and delay sweeps and a speed "
                f"sweep: {', '.join(LABELS[c] for c in BASELINES)} against our published "
                "designs, seeded trials on the campaigns engine (resumable); writes stress.md, "
                "detail.md, targets.md, headline.md, stress.json and figures. Needs "
                "lagmpc[rotorpy].",
    add_arguments=_arguments, run=_run, check=_check, common_options=False,
    writes=lambda args: args.rerun is None,
    published=(Published(args=("--campaign-dir", "results/stress-campaign")),),
    readme_blocks={"stress": "headline.md"}, slow=True)
"""The study: ``lagmpc stress``."""

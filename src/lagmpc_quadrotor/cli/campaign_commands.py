"""Campaign sub-commands: montecarlo, sweep, and re-running one campaign run."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ._common import _err, _progress, _simulate_json, _write_plots

__all__ = ["add_parsers", "cmd_simulate_campaign_run"]


def _campaign_base(args: argparse.Namespace) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """The nominal configuration (scenario + --config + constant --set) and the random
    ``--set KEY=DIST`` items; raises ConfigError or DistributionError."""
    from lagmpc.campaigns import split_settings

    from ..scenarios import load_scenario

    consts, dists = split_settings(args.set)
    base = load_scenario(args.scenario, config_file=args.config, settings=consts)
    return base, dists


def _run_campaign_cli(args: argparse.Namespace, spec: Any, *, design_note: bool = False
                      ) -> tuple[Any, Any] | int:
    from lagmpc.campaigns import CampaignDirError, load_records, run_campaign

    from ..scenarios.campaign_runner import warm_up

    log = None if args.quiet else _progress
    warm_up(spec)  # numba compiles here (once, with the CLI's notice), not in each worker
    try:
        rep = run_campaign(spec, args.out, executor=args.executor, workers=args.workers,
                           batch_size=args.batch, scheduler=args.scheduler, quiet=args.quiet,
                           log=log)
    except (CampaignDirError, ValueError) as exc:
        return _err(str(exc))
    except ImportError as exc:
        return _err(str(exc))
    cols = load_records(rep.out)
    if log:
        log(f"{rep.ran} runs done ({rep.failed} not completed), {rep.skipped} already "
            f"recorded, in {rep.wall_s:.1f} s with {rep.executor} ({rep.workers} workers, "
            f"batches of {rep.batch_size}); records in {rep.out}")
        if design_note and "time.design_s" in cols and len(cols["run"]) >= 8:
            designs = int(np.sum(np.asarray(cols["time.design_s"], dtype=float) > 0))
            if designs > 0.5 * len(cols["run"]):
                from ..scenarios.campaign_runner import RUN_ONLY

                log(f"note: {designs} controller designs for {len(cols['run'])} runs: a drawn "
                    "key outside the run-only sections (" + ", ".join(RUN_ONLY) + ") counts "
                    "as part of the design; with --design nominal, vehicle.* draws do not")
    return rep, cols


def _exec_json(rep: Any) -> dict[str, Any]:
    return {"out": str(rep.out), "runs": rep.n_runs, "ran": rep.ran, "skipped": rep.skipped,
            "failed": rep.failed, "executor": rep.executor, "workers": rep.workers,
            "batch_size": rep.batch_size, "wall_s": rep.wall_s, "dashboard": rep.dashboard,
            "runs_per_s": rep.ran / rep.wall_s if rep.wall_s > 0 else None}


def _save_figures(figs: dict[str, Any], out: Any) -> list[str]:

    import matplotlib.pyplot as plt

    d = Path(out) / "figures"
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fig in figs.items():
        path = d / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(str(path))
    return paths


_HIST = ("rmse_xyz", "rmse_x", "rmse_y", "rmse_z", "max_tilt_deg", "time.step_median_us")


def cmd_montecarlo(args: argparse.Namespace) -> int:

    from lagmpc.campaigns import DistributionError, KeyPathError, summarize
    from lagmpc.campaigns.summary import summary_markdown

    from ..scenarios import ConfigError
    from ..scenarios.campaign_runner import make_spec

    if args.runs < 1:
        return _err(f"--runs must be a positive integer, got {args.runs}")
    try:
        base, dists = _campaign_base(args)
        spec = make_spec("montecarlo", base, seed=args.seed, replicates=args.runs,
                         distributions=dists, design=args.design)
    except (ConfigError, DistributionError, KeyPathError, ValueError) as exc:
        return _err(str(exc))
    args.out = args.out or f"results/montecarlo-{args.scenario}"
    got = _run_campaign_cli(args, spec, design_note=True)
    if isinstance(got, int):
        return got
    rep, cols = got
    summ = summarize(cols)
    md = summary_markdown(summ, title=f"Monte Carlo: {args.scenario}, {spec.n_runs} runs, "
                                      f"seed {spec.seed}")
    if dists:
        md += "\nDrawn: " + ", ".join(f"`{k} = {t}`" for k, t in dists) + "\n"
    out = Path(rep.out)
    (out / "summary.md").write_text(md)
    (out / "summary.json").write_text(json.dumps({"summary": summ,
                                                  "execution": _exec_json(rep)},
                                                 indent=1, allow_nan=True))
    figs: list[str] = []
    if not args.no_figures:
        try:
            from lagmpc.campaigns.plotting import (
                plot_error_vs_parameters,
                plot_failure_region,
                plot_histograms,
            )

            title = f"{args.scenario}: {spec.n_runs} runs"
            fd = {"histograms": plot_histograms(cols, [m for m in _HIST if m in cols],
                                                title=title)}
            keys = [k for k, _ in dists]
            numeric = [k for k in keys
                       if np.asarray(cols[f"param:{k}"]).dtype.kind in "fiu"]
            if numeric:
                fd["error_vs_parameters"] = plot_error_vs_parameters(cols, "rmse_xyz", numeric,
                                                                     title=title)
                fd["failure_region"] = plot_failure_region(cols, numeric, title=title)
            figs = _save_figures(fd, out)
        except ImportError:
            print("lagmpc: figures skipped (pip install 'lagmpc[plot]')", file=sys.stderr)
    if args.json:
        print(json.dumps({"summary": summ, "execution": _exec_json(rep), "figures": figs},
                         allow_nan=True))
    else:
        print(md)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:

    from lagmpc.campaigns import (
        DistributionError,
        GridError,
        KeyPathError,
        best_points,
        grid_points,
        lhs_points,
        pareto_front,
        parse_grid,
        point_table,
        summarize,
    )
    from lagmpc.campaigns.summary import points_markdown

    from ..scenarios import ConfigError, validate
    from ..scenarios.campaign_runner import ERROR_METRIC, STEP_TIME, make_spec

    if args.seeds < 1:
        return _err(f"--seeds must be a positive integer, got {args.seeds}")
    if not args.grid:
        return _err("sweep needs at least one --grid KEY=lo:hi:n or KEY=v1,v2,...")
    try:
        base, dists = _campaign_base(args)
        axes = [parse_grid(g) for g in args.grid]
        points = (lhs_points(axes, args.lhs, args.seed) if args.lhs
                  else grid_points(axes))
        spec = make_spec("sweep", base, seed=args.seed, replicates=args.seeds,
                         distributions=dists, points=points, design=args.design)
        for i in range(spec.n_points):  # every design point must be a valid configuration
            validate(spec.run_config(i * spec.replicates)[2])
    except (ConfigError, DistributionError, GridError, KeyPathError, ValueError) as exc:
        return _err(str(exc))
    args.out = args.out or f"results/sweep-{args.scenario}"
    got = _run_campaign_cli(args, spec)
    if isinstance(got, int):
        return got
    rep, cols = got
    rows = point_table(cols, error=ERROR_METRIC, cost=STEP_TIME)
    front = pareto_front(rows, ("failure_rate", ERROR_METRIC, STEP_TIME))
    best = best_points(rows, error=ERROR_METRIC, cost=STEP_TIME, k=args.top)
    criterion = (f"lowest failure rate, then lowest median {ERROR_METRIC} (m, after the "
                 f"transient, completed runs), then lowest median {STEP_TIME}")
    md = points_markdown(best, error=ERROR_METRIC, cost=STEP_TIME,
                         title=f"Best {len(best)} of {len(rows)} designs ({criterion})")
    md += "\n" + points_markdown([rows[i] for i in front], error=ERROR_METRIC, cost=STEP_TIME,
                                 title="Pareto front (failure rate, error, step time)")
    summ = summarize(cols)
    out = Path(rep.out)
    (out / "points.md").write_text(points_markdown(rows, error=ERROR_METRIC, cost=STEP_TIME,
                                                   title="All design points"))
    (out / "summary.md").write_text(md)
    payload = {"criterion": criterion, "best": best, "pareto": [rows[i] for i in front],
               "points": rows, "summary": summ, "execution": _exec_json(rep)}
    (out / "summary.json").write_text(json.dumps(payload, indent=1, allow_nan=True))
    figs: list[str] = []
    if not args.no_figures:
        try:
            from lagmpc.campaigns.plotting import plot_pareto

            keys = [a.key for a in axes]

            def label(r: dict[str, Any]) -> str:
                return ", ".join(f"{k.split('.')[-1]}={r[k]:.3g}" if isinstance(r.get(k), float)
                                 else f"{k.split('.')[-1]}={r.get(k)}" for k in keys)
            fig = plot_pareto(rows, front, error=ERROR_METRIC, cost=STEP_TIME, label=label,
                              title=f"Sweep {args.scenario}: {len(rows)} designs x "
                                    f"{spec.replicates} seeds")
            figs = _save_figures({"pareto": fig}, out)
        except ImportError:
            print("lagmpc: figures skipped (pip install 'lagmpc[plot]')", file=sys.stderr)
    if args.json:
        payload["figures"] = figs
        print(json.dumps(payload, allow_nan=True))
    else:
        print(md)
    return 0


def cmd_simulate_campaign_run(args: argparse.Namespace) -> int:
    """``simulate --run-seed`` / ``simulate --campaign DIR --run I``: one campaign run alone,
    with a freshly designed controller."""
    from lagmpc.campaigns import (
        CampaignDirError,
        CampaignSpec,
        DistributionError,
        KeyPathError,
        apply_parameters,
        draw_parameters,
        read_manifest,
    )

    from ..scenarios import ConfigError, build, run, scenario_input_bounds, validate
    from ..scenarios.campaign_runner import SEED_KEY, design_config

    try:
        if args.campaign:
            if args.run is None:
                return _err("--campaign needs --run I")
            spec = CampaignSpec.from_dict(read_manifest(args.campaign)["spec"])
            if spec.base.get("name") != args.scenario:
                return _err(f"campaign {args.campaign!r} is of scenario "
                            f"{spec.base.get('name')!r}, not {args.scenario!r}")
            rseed, values, cfg = spec.run_config(args.run)
            base, design = spec.base, str(spec.options.get("design", "nominal"))
        else:
            if args.run_seed < 0:
                return _err(f"--run-seed must be non-negative, got {args.run_seed}")
            base, dists = _campaign_base(args)
            from lagmpc.campaigns import parse_distribution

            rseed = int(args.run_seed)
            values = draw_parameters(base, [(k, parse_distribution(t, key=k))
                                            for k, t in dists], rseed)
            cfg = apply_parameters(base, values, rseed, SEED_KEY)
            design = args.design
        validate(cfg)
        dcfg = design_config(cfg, base, design)
        validate(dcfg)
    except (ConfigError, DistributionError, KeyPathError, CampaignDirError, ValueError) as exc:
        return _err(str(exc))
    from ..scenarios.campaign_runner import record_of

    res = run(cfg, controller=build(dcfg)[0], bounds=scenario_input_bounds(dcfg))
    rec = {"seed": rseed, **{f"param:{k}": v for k, v in values.items()}, **record_of(res)}
    if args.plots:
        try:
            _write_plots(res, args.plots)
        except ImportError:
            return _err("--plots needs matplotlib: pip install 'lagmpc[plot]'")
    if args.json:
        out = _simulate_json(res)
        out["record"] = rec
        print(json.dumps(out, allow_nan=True))
    else:
        print(f"{cfg['name']} run seed {rseed} ({design} design): {res.result.message}")
        for k, v in rec.items():
            print(f"  {k:<24} {v}")
    return 0 if res.result.success else 1


def _add_campaign_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name (see 'lagmpc scenarios')")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file overriding the scenario")
    p.add_argument("--set", action="append", default=[], metavar="KEY=DIST",
                   help="a constant (KEY=VALUE, as in simulate) or a distribution: "
                        "uniform(a,b), normal(mu,sigma), lognormal(mu,sigma), "
                        "choice(v1,v2,...); KEY may index lists, e.g. "
                        "simulation.external_force[0] (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed S (default 0)")
    p.add_argument("--design", choices=("nominal", "run"), default="nominal",
                   help="controller designed for the nominal vehicle (default; drawn "
                        "vehicle.* keys are a model mismatch) or for each run's configuration")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default results/<command>-<scenario>); a re-run "
                        "with the same DIR resumes and skips finished runs")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a local cluster)")
    p.add_argument("--workers", type=int, metavar="W",
                   help="local worker processes (default: CPU count; 1 = serial)")
    p.add_argument("--batch", type=int, metavar="B", help="runs per task (default: automatic)")
    p.add_argument("--executor", choices=("auto", "serial", "processes", "dask"),
                   default="auto", help="execution path (default auto: Dask if installed)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar or messages")


def _add_campaign_parsers(sub: Any) -> None:
    mc = sub.add_parser("montecarlo", help="Monte Carlo robustness campaign of one scenario",
                        description="Run a scenario N times with parameters drawn from "
                                    "distributions; write per-run records (Parquet), "
                                    "summary.md/json and figures to --out.")
    _add_campaign_options(mc)
    mc.add_argument("--runs", type=int, required=True, metavar="N", help="number of runs")
    mc.set_defaults(func=cmd_montecarlo)

    sw = sub.add_parser("sweep", help="tuning sweep: a grid or Latin hypercube of designs",
                        description="Run every design point of a grid (or --lhs K Latin "
                                    "hypercube points) with M seeds each; write records, "
                                    "points.md, summary.md/json and a Pareto figure.")
    _add_campaign_options(sw)
    sw.add_argument("--grid", action="append", default=[], metavar="KEY=lo:hi:n|v1,v2,...",
                    help="a swept key (repeatable)")
    sw.add_argument("--lhs", type=int, metavar="K",
                    help="K Latin hypercube points in the --grid box instead of the full grid")
    sw.add_argument("--seeds", type=int, default=1, metavar="M",
                    help="Monte Carlo runs per design point (default 1)")
    sw.add_argument("--top", type=int, default=5, help="how many best designs to list")
    sw.set_defaults(func=cmd_sweep)


def add_parsers(sub: Any) -> None:
    """Register the sub-commands of this module."""
    _add_campaign_parsers(sub)

"""``lagmpc`` command line: reproduce, simulate, scenarios (and more as they are added).

Exit codes:

* 0 -- success (also when the reader of stdout closes the pipe early, e.g. ``| head``);
* 1 -- a run did not complete: it diverged, became non-finite, or a QP failed with
  ``controller.on_failure = 'raise'``;
* 2 -- bad usage or configuration (at load or build time, or an unusable output location),
  with one line on stderr saying what to change;
* 130 -- interrupted (Ctrl-C).

Output locations (``--out``, ``--plots``) are checked and created before any simulation;
files are written to a temporary directory and moved into place only when all succeeded.
Progress goes to stderr: message lines unless ``-q``, and a progress bar when stderr is a
terminal and ``tqdm`` is installed (the ``cli`` extra). ``--json`` keeps stdout one JSON
object (``null`` for a metric that cannot be computed, never NaN).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__

__all__ = ["EXIT_CONFIG", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_RUN_FAILED", "main"]

EXIT_OK, EXIT_RUN_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


def _err(msg: str) -> int:
    print(f"lagmpc: error: {msg}", file=sys.stderr)
    return EXIT_CONFIG


def _warn(msg: str) -> None:
    print(f"lagmpc: warning: {msg}", file=sys.stderr)


def _progress(msg: str) -> None:
    print(f"[lagmpc] {msg}", file=sys.stderr, flush=True)


def _dumps(obj: Any, **kwargs: Any) -> str:
    """JSON text with NaN/inf replaced by null (strict JSON: ``allow_nan=False``)."""
    from ..sim.metrics import finite_or_none

    return json.dumps(finite_or_none(obj), allow_nan=False, **kwargs)


class _Progress:
    """Progress on stderr: message lines (unless quiet) and, on a terminal with tqdm, a bar
    over the steps of the current run."""

    def __init__(self, *, quiet: bool, lines: bool = True) -> None:
        self.quiet = quiet
        self.lines = lines and not quiet
        self.bar: Any = None
        self.desc = ""
        self.tasks = 0
        self._tqdm: Any = None
        if not quiet and _stderr_is_tty():
            try:
                from tqdm import tqdm
            except ImportError:  # the cli extra is optional
                tqdm = None
            self._tqdm = tqdm

    @property
    def bar_enabled(self) -> bool:
        return self._tqdm is not None

    def message(self, msg: str) -> None:
        self.close()
        self.desc = msg
        if self.lines:
            _progress(msg)

    def steps(self, k: int, total: int) -> None:
        if self._tqdm is None:
            return
        if self.bar is None:
            self.bar = self._tqdm(total=total, desc=self.desc[:40] or "simulating",
                                  unit="step", file=sys.stderr, leave=False,
                                  dynamic_ncols=True)
        self.bar.update(k - self.bar.n)
        if k >= total:
            self.close()

    def task(self, msg: str) -> None:
        """A message that starts the next of an unknown number of tasks (a counter bar)."""
        self.message(msg)
        self.tasks += 1
        if self._tqdm is not None:
            self.bar = self._tqdm(total=None, desc=msg[:40], file=sys.stderr, leave=False,
                                  initial=self.tasks, unit="task")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _stderr_is_tty() -> bool:
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


class _OutputError(Exception):
    """An output location that cannot be used (exit 2)."""


def _prepare_dir(path: str, option: str, created: list[Path]) -> Path:
    """Check (and create) an output directory before any simulation runs: not an existing
    file, creatable, writable. Directories created here are recorded in ``created`` so that
    they can be removed again (when still empty) if the command fails."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise _OutputError(f"{option} {str(out)!r} is an existing file; give a directory")
    missing = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _OutputError(f"{option} {str(out)!r} cannot be created: "
                           f"{exc.strerror or exc}") from exc
    created.extend(reversed(missing))
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise _OutputError(f"{option} {str(out)!r} is not writable: "
                           f"{exc.strerror or exc}") from exc
    return out


def _remove_if_empty(created: list[Path]) -> None:
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            break


def _need_matplotlib(what: str) -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:
        raise _OutputError(f"{what} needs matplotlib: pip install 'lagmpc[plot]'") from exc


def _print_notes(runs: Any) -> None:
    seen = set()
    for r in runs:
        for note in r.metrics.notes:
            if note not in seen:
                seen.add(note)
                _warn(note)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper.reproduce import run_reproduction, table3_markdown, write_outputs

    if not args.no_figures:
        _need_matplotlib("figures (or use --no-figures)")
    _prepare_dir(args.out, "--out", args.created)
    prog = _Progress(quiet=args.quiet)
    try:
        rep = run_reproduction(settings=tuple(args.set), progress=prog.message,
                               step_progress=prog.steps)
    finally:
        prog.close()
    failed = [f"{k[0]}/{k[1]}" for k, r in rep.runs.items() if not r.result.success]
    paths = write_outputs(rep, args.out, figures=not args.no_figures)
    _print_notes(rep.runs.values())
    print(table3_markdown(rep))
    if not args.quiet:
        _progress("wrote " + ", ".join(str(p) for p in paths))
    if failed:
        print(f"lagmpc: runs did not complete: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _simulate_json(run: Any) -> dict[str, Any]:
    m = run.metrics
    return {
        "scenario": run.config["name"],
        "plant": run.config["plant"],
        "exit_status": run.result.exit_status.value,
        "metrics": {"rmse": m.rmse, "mae": m.mae, "mean_error": m.mean_error,
                    "max_error": m.max_error, "rmse_steady": m.rmse_steady,
                    "max_error_steady": m.max_error_steady, "transient": m.transient},
        "qp": {"nonconverged": m.qp_nonconverged, "fallbacks": m.fallbacks,
               "iterations_mean": m.iterations_mean, "active_steps_share": m.active_steps_share,
               "solve_time_median_us": m.solve_time_median_us,
               "solve_time_p99_us": m.solve_time_p99_us},
        "constraints": {"max_violation": m.max_violation, "u_margin_low": m.u_margin_low,
                        "u_margin_high": m.u_margin_high, "du_margin_low": m.du_margin_low,
                        "du_margin_high": m.du_margin_high,
                        "steps_on_bounds": m.steps_on_bounds, "max_slack": m.max_slack},
        "plant_saturated_steps": m.saturated_steps,
        "config": dict(run.config),
    }


def _write_plots(res: Any, out_dir: str) -> None:
    """Figures of one run (3-D track, torques, thrust, tracking error) into ``out_dir``,
    written to a temporary directory first and moved into place when all succeeded."""
    import shutil
    import tempfile

    import matplotlib.pyplot as plt

    from .plotting import plot_thrust, plot_torques, plot_track_3d, plot_tracking_error

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = res.config["name"]
    title = f"{name}, {res.config['plant']} plant"
    with tempfile.TemporaryDirectory(dir=out, prefix=".tmp-") as tmp:
        names = []
        for suffix, fig in (("track", plot_track_3d(res.result, title=title)),
                            ("torques", plot_torques(res.result, res.bounds, title=title)),
                            ("thrust", plot_thrust(res.result, res.bounds, title=title)),
                            ("error", plot_tracking_error({name: res.result}, title=title))):
            fname = f"{name}_{suffix}.png"
            fig.savefig(Path(tmp) / fname, dpi=110)
            plt.close(fig)
            names.append(fname)
        for fname in names:
            shutil.move(str(Path(tmp) / fname), out / fname)


def cmd_simulate(args: argparse.Namespace) -> int:
    from .scenarios import load_scenario, run

    if getattr(args, "run_seed", None) is not None or getattr(args, "campaign", None):
        return cmd_simulate_campaign_run(args)
    cfg = load_scenario(args.scenario, config_file=args.config, settings=args.set)
    if args.plots:
        _need_matplotlib("--plots")
        _prepare_dir(args.plots, "--plots", args.created)
    prog = _Progress(quiet=args.quiet, lines=False)
    prog.message(f"{cfg['name']} ({cfg['plant']})")
    try:
        res = run(cfg, progress=prog.steps)
    finally:
        prog.close()
    if args.plots:
        _write_plots(res, args.plots)
    _print_notes([res])
    if args.json:
        print(_dumps(_simulate_json(res)))
    else:
        m = res.metrics
        print(f"{cfg['name']} on the {cfg['plant']} plant: {res.result.message}")
        for name in ("rmse", "mae", "mean_error", "max_error", "rmse_steady"):
            v = getattr(m, name)
            vals = "–" if v is None else ", ".join(f"{x:.4g}" for x in v)
            print(f"  {name:<12} [x, y, z] m: {vals}")
        med = "–" if m.solve_time_median_us is None else f"{m.solve_time_median_us:.0f} us"
        print(f"  QP non-converged: {m.qp_nonconverged}, fallbacks: {m.fallbacks}, "
              f"max bound violation: {m.max_violation:.2e}, "
              f"controller median {med}")
    return EXIT_OK if res.result.success else EXIT_RUN_FAILED


def cmd_report(args: argparse.Namespace) -> int:
    from .paper.report import report_markdown, run_report, write_report

    if not args.no_figures:
        _need_matplotlib("figures (or use --no-figures)")
    _prepare_dir(args.out, "--out", args.created)
    prog = _Progress(quiet=args.quiet)
    try:
        runs = run_report(settings=tuple(args.set), progress=prog.message,
                          step_progress=prog.steps)
    finally:
        prog.close()
    paths = write_report(runs, args.out, figures=not args.no_figures)
    _print_notes(runs.values())
    print(report_markdown(runs))
    if not args.quiet:
        _progress("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _load_benchmark() -> Any:
    """The side-by-side benchmark lives in ``benchmarks/`` of a source checkout, outside the
    installed package (it imports the peer solvers, which are not library dependencies)."""
    import importlib.util
    from pathlib import Path

    name = "lagmpc_benchmarks_bench"
    if name in sys.modules:
        return sys.modules[name]
    path = Path(__file__).resolve().parents[3] / "benchmarks" / "bench.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def cmd_bench(args: argparse.Namespace) -> int:
    bench = _load_benchmark()
    if bench is None:
        return _err("the benchmark runs from a source checkout (benchmarks/bench.py), "
                    "with pip install -e '.[bench]'")
    bench_markdown, run_bench = bench.bench_markdown, bench.run_bench
    prog = _Progress(quiet=args.quiet, lines=not args.json)
    try:
        data = run_bench(quick=args.quick, progress=prog.task)
    finally:
        prog.close()
    if args.json:
        print(_dumps(data))
    else:
        print(bench_markdown(data))
    return 0


def cmd_codegen(args: argparse.Namespace) -> int:
    from ..codegen import BuildError, build_executable, build_shared, generate
    from .scenarios import ConfigError, build, load_scenario

    if args.scenario is None and args.config is None:
        return _err("give a SCENARIO or --config FILE")
    try:
        cfg = load_scenario(args.scenario or "paper-circle", config_file=args.config,
                            settings=args.set)
    except ConfigError as exc:
        return _err(str(exc))
    ctrl = build(cfg)[0]
    if not hasattr(ctrl, "qp"):
        return _err(f"controller.kind = {cfg['controller']['kind']!r} has no online QP to "
                    "generate (use kind = 'laguerre')")
    try:
        code = generate(ctrl, args.out, precision=args.precision, prefix=args.prefix,
                        store_gram=args.store_gram)
    except ValueError as exc:
        return _err(str(exc))
    print(f"wrote {', '.join(p.name for p in code.files.values())} to {code.out_dir}")
    print(f"constant data {code.data_bytes} B + workspace {code.workspace_bytes} B = "
          f"{code.total_bytes} B ({code.total_bytes / 1024:.1f} KiB), {code.precision} "
          f"precision, Gram matrix {'stored' if code.store_gram else 'not stored'}")
    if args.build:
        try:
            paths = [build_shared(code), build_executable(code, "example"),
                     build_executable(code, "bench")]
        except BuildError as exc:
            print(f"lagmpc: error: {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        print("built " + ", ".join(str(p) for p in paths))
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenarios import list_scenarios

    items = list_scenarios()
    width = max(map(len, items))
    for name, desc in items.items():
        print(f"{name:<{width}}  {desc}")
    return 0


# ---------------------------------------------------------------------------- campaigns
def _campaign_base(args: argparse.Namespace) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """The nominal configuration (scenario + --config + constant --set) and the random
    ``--set KEY=DIST`` items; raises ConfigError or DistributionError."""
    from ..campaigns import split_settings
    from .scenarios import load_scenario

    consts, dists = split_settings(args.set)
    base = load_scenario(args.scenario, config_file=args.config, settings=consts)
    return base, dists


def _run_campaign_cli(args: argparse.Namespace, spec: Any, *, design_note: bool = False
                      ) -> tuple[Any, Any] | int:
    from ..campaigns import CampaignDirError, load_records, run_campaign

    log = None if args.quiet else _progress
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
                from .scenarios.campaign import RUN_ONLY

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
    from pathlib import Path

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
    from pathlib import Path

    from ..campaigns import DistributionError, KeyPathError, summarize
    from ..campaigns.summary import summary_markdown
    from .scenarios import ConfigError
    from .scenarios.campaign import make_spec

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
            from ..campaigns.plotting import (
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
    from pathlib import Path

    from ..campaigns import (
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
    from ..campaigns.summary import points_markdown
    from .scenarios import ConfigError, validate
    from .scenarios.campaign import ERROR_METRIC, STEP_TIME, make_spec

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
            from ..campaigns.plotting import plot_pareto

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
    from ..campaigns import (
        CampaignDirError,
        CampaignSpec,
        DistributionError,
        KeyPathError,
        apply_parameters,
        draw_parameters,
        read_manifest,
    )
    from .scenarios import ConfigError, build, run, scenario_input_bounds, validate
    from .scenarios.campaign import SEED_KEY, design_config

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
            from ..campaigns import parse_distribution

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
    from .scenarios.campaign import record_of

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


def cmd_rotorpy_baseline(args: argparse.Namespace) -> int:
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        return _err("rotorpy-baseline needs RotorPy: pip install 'lagmpc[rotorpy]'")
    from pathlib import Path

    from .paper.rotorpy_baseline import (
        TRAJECTORIES,
        agreement_markdown,
        baseline_markdown,
        run_baseline,
    )
    from .scenarios import ConfigError

    if args.agreement:
        try:
            print(agreement_markdown(duration=args.duration, settings=tuple(args.set)))
        except (ConfigError, ValueError) as exc:
            return _err(str(exc))
        return 0

    _prepare_dir(args.out, "--out", args.created)  # before any run (issue 9)
    trajs = tuple(args.trajectory) or (TRAJECTORIES[:1] if args.quick else TRAJECTORIES)
    conds = tuple(args.condition) or (("lag 5 ms", "lag 30 ms") if args.quick else ())
    kw = {"conditions": conds} if conds else {}
    try:
        rows = run_baseline(trajectories=trajs, duration=args.duration, settings=tuple(args.set),
                            progress=None if args.quiet else _progress, **kw)
    except (ConfigError, ValueError) as exc:
        return _err(str(exc))
    md = baseline_markdown(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "rotorpy_baseline.md").write_text(md + "\n")
    print(md)
    if not args.quiet:
        _progress(f"wrote {out / 'rotorpy_baseline.md'}")
    return 0


def cmd_margins(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .paper.margins import margin_markdown, margin_table, plot_margins
    from .scenarios import ConfigError

    try:
        tab = margin_table(settings=tuple(args.set), progress=None if args.quiet else _progress)
    except ConfigError as exc:
        return _err(str(exc))
    text = margin_markdown(tab)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "margins.md").write_text(text)
    print(text)
    if not args.no_figures:
        try:
            plot_margins(tab, out / "margins.png")
        except ImportError:
            return _err("figures need matplotlib: pip install 'lagmpc[plot]' (or --no-figures)")
    return 0


def cmd_robustness(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .paper.robustness import SCENARIOS, robustness_markdown, robustness_rows, run_robustness
    from .scenarios import ConfigError

    try:
        runs = run_robustness(scenarios=tuple(args.scenario or SCENARIOS),
                              settings=tuple(args.set),
                              progress=None if args.quiet else _progress)
    except ConfigError as exc:
        return _err(str(exc))
    text = robustness_markdown(runs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.md").write_text(text)
    (out / "robustness.json").write_text(json.dumps(robustness_rows(runs), indent=1))
    print(text)
    return 0


def _add_output_options(p: argparse.ArgumentParser) -> None:
    """Options shared by the commands that run several scenarios and write files."""
    p.add_argument("--out", default="results", metavar="DIR",
                   help="output directory (default: results)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a configuration key in every run (repeatable)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress messages")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = argparse.ArgumentParser(
        prog="lagmpc", description="Laguerre-function MPC for quadrotor reference tracking.")
    p.add_argument("--version", action="version", version=f"lagmpc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("reproduce", help="run the seed paper's experiments and write Table 3",
                       description="Run paper-circle and paper-helix with Table 2's settings on "
                                   "the linear and the nonlinear plant; write table3.md, "
                                   "metrics.json and the figures.")
    _add_output_options(r)
    r.set_defaults(func=cmd_reproduce)

    s = sub.add_parser("simulate", help="run one scenario",
                       description="Run one scenario and print its metrics.")
    s.add_argument("scenario", help="scenario name (see 'lagmpc scenarios')")
    s.add_argument("--config", metavar="FILE.toml", help="TOML file overriding the scenario")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key, e.g. --set controller.N=8 (repeatable)")
    s.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    s.add_argument("--plots", metavar="DIR", help="also write the run's figures (PNG) to DIR")
    s.add_argument("--run-seed", type=int, metavar="SEED",
                   help="re-run one campaign run: draw the --set distributions with this run "
                        "seed (a campaign's 'seed' column) and set simulation.seed to it")
    s.add_argument("--design", choices=("nominal", "run"), default="nominal",
                   help="with --run-seed: as the campaign's --design")
    s.add_argument("--campaign", metavar="DIR", help="re-run run --run I of the campaign in DIR")
    s.add_argument("--run", type=int, metavar="I", help="with --campaign: the run index")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_simulate)

    rp = sub.add_parser("report", help="constrained MPC against baselines where limits bind",
                        description="Run the binding scenarios with the constrained MPC (with "
                                    "and without preview), the clipped unconstrained MPC and "
                                    "a clipped LQR; write report.md, report.json, figures.")
    _add_output_options(rp)
    rp.set_defaults(func=cmd_report)

    b = sub.add_parser("bench", help="benchmark the online step against peer QP solvers",
                       description="Time our compiled and reference steps, daqp, quadprog, "
                                   "osqp and the classical DMPC on recorded closed-loop QPs.")
    b.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    b.add_argument("--quick", action="store_true", help="fewer steps, no Np = 500 case")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress messages or bar")
    b.set_defaults(func=cmd_bench)

    cg = sub.add_parser("codegen", help="generate the C99 code of a scenario's online step",
                        description="Write a self-contained C99 library (header, step, data, "
                                    "README, example main.c, replay harness) of the scenario's "
                                    "controller step.")
    cg.add_argument("scenario", nargs="?",
                    help="scenario name (see 'lagmpc scenarios'; with only --config, the file "
                         "applies on top of paper-circle)")
    cg.add_argument("--config", metavar="FILE.toml", help="TOML file overriding the scenario")
    cg.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override one key (repeatable)")
    cg.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cg.add_argument("--precision", choices=("double", "single"), default="double")
    cg.add_argument("--prefix", default="lagmpc", help="C identifier prefix (default lagmpc)")
    gram = cg.add_mutually_exclusive_group()
    gram.add_argument("--store-gram", dest="store_gram", action="store_true", default=None,
                      help="store the Gram matrix (default in double precision)")
    gram.add_argument("--no-store-gram", dest="store_gram", action="store_false",
                      help="recompute Gram products from the rows (default in single)")
    cg.add_argument("--build", action="store_true",
                    help="also compile the shared library, the example and the harness")
    cg.set_defaults(func=cmd_codegen)

    _add_campaign_parsers(sub)
    rb = sub.add_parser("rotorpy-baseline",
                        help="RotorPy's SE3Control beside our designs, flown in RotorPy",
                        description="Fly the paper design, the preview design and RotorPy's "
                                    "SE3Control in RotorPy under motor lag 5/30/50 ms, drag + "
                                    "constant wind, and both; print and write "
                                    "rotorpy_baseline.md (completed?, steady error, max true "
                                    "tilt). Needs lagmpc[rotorpy].")
    rb.add_argument("--out", default="results", metavar="DIR",
                    help="output directory (default: results)")
    rb.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a configuration key in every run (repeatable)")
    rb.add_argument("--duration", type=float, default=40.0, help="flight time, s (default 40)")
    rb.add_argument("--trajectory", action="append", default=[], metavar="SCENARIO",
                    help="scenario to fly (repeatable; default paper-circle, paper-helix, "
                         "fast-circle)")
    rb.add_argument("--condition", action="append", default=[], metavar="NAME",
                    help="condition (repeatable): 'lag 5 ms', 'lag 30 ms', 'lag 50 ms', "
                         "'drag+wind', 'lag 30 ms+drag+wind' (default: all)")
    rb.add_argument("--quick", action="store_true",
                    help="paper-circle under lag 5 and 30 ms only")
    rb.add_argument("--agreement", action="store_true",
                    help="instead: our nonlinear plant vs RotorPy on the same runs (5 ms lag)")
    rb.add_argument("-q", "--quiet", action="store_true", help="no progress messages")
    rb.set_defaults(func=cmd_rotorpy_baseline)
    mg = sub.add_parser("margins", help="closed-loop spectral radius against motor lag",
                        description="Spectral radius of the unconstrained loop of each design "
                                    "on the hover model with a first-order thrust/torque lag "
                                    "(0-60 ms) and 0 or 1 sample of delay; writes margins.md "
                                    "and margins.png.")
    _add_output_options(mg)
    mg.set_defaults(func=cmd_margins)

    rb = sub.add_parser("robustness", help="designs x realistic scenarios on the nonlinear plant",
                        description="Run the paper, actuator-aware and fast-rate designs on "
                                    "the realistic scenarios (lag, delay, mismatch, wind, "
                                    "gusts, noise, Kalman filter); writes robustness.md/json.")
    _add_output_options(rb)
    rb.add_argument("--scenario", action="append", metavar="NAME",
                    help="only this scenario (repeatable)")
    rb.set_defaults(func=cmd_robustness)

    ls = sub.add_parser("scenarios", help="list the shipped scenarios")
    ls.set_defaults(func=cmd_scenarios)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lagmpc`` command; returns the exit code (see the module doc)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.created = []
    code = EXIT_CONFIG
    try:
        code = _run_command(args)
    finally:
        if code != EXIT_OK:
            _remove_if_empty(args.created)
    return code


def _run_command(args: argparse.Namespace) -> int:
    """Run the sub-command, turning every expected failure into a message and exit code."""
    from ..control.types import QPFailureError
    from .scenarios import ConfigError

    try:
        code = int(args.func(args))
        sys.stdout.flush()
        return code
    except (ConfigError, _OutputError) as exc:
        return _err(str(exc))
    except QPFailureError as exc:
        print(f"lagmpc: error: the run stopped: {exc}, and controller.on_failure = 'raise' "
              "stops at the first failed QP (use 'exact', 'hold' or 'clip' to continue)",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    except MemoryError:
        return _err("out of memory: lower controller.Np, controller.N, the constraint "
                    "instants or duration / controller.dt")
    except KeyboardInterrupt:
        print("lagmpc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader closed stdout (e.g. `| head`): stop quietly. Point stdout at devnull so
        # that the interpreter's final flush does not report the broken pipe again.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

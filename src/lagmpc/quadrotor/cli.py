"""``lagmpc`` command line: reproduce, simulate, scenarios (and more as they are added).

Exit codes: 0 success, 1 a run failed (diverged or non-finite), 2 bad usage or configuration.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from .._version import __version__

__all__ = ["main"]


def _err(msg: str) -> int:
    print(f"lagmpc: error: {msg}", file=sys.stderr)
    return 2


def _progress(msg: str) -> None:
    print(f"[lagmpc] {msg}", file=sys.stderr, flush=True)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper.reproduce import run_reproduction, table3_markdown, write_outputs
    from .scenarios import ConfigError

    try:
        rep = run_reproduction(settings=tuple(args.set),
                               progress=None if args.quiet else _progress)
    except ConfigError as exc:
        return _err(str(exc))
    failed = [f"{k[0]}/{k[1]}" for k, r in rep.runs.items() if not r.result.success]
    try:
        paths = write_outputs(rep, args.out, figures=not args.no_figures)
    except ImportError:
        return _err("figures need matplotlib: pip install 'lagmpc[plot]' (or use --no-figures)")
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
    """Figures of one run (3-D track, torques, thrust, tracking error) into ``out_dir``."""
    from pathlib import Path

    import matplotlib.pyplot as plt

    from .plotting import plot_thrust, plot_torques, plot_track_3d, plot_tracking_error

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = res.config["name"]
    title = f"{name}, {res.config['plant']} plant"
    for suffix, fig in (("track", plot_track_3d(res.result, title=title)),
                        ("torques", plot_torques(res.result, res.bounds, title=title)),
                        ("thrust", plot_thrust(res.result, res.bounds, title=title)),
                        ("error", plot_tracking_error({name: res.result}, title=title))):
        fig.savefig(out / f"{name}_{suffix}.png", dpi=110)
        plt.close(fig)


def cmd_simulate(args: argparse.Namespace) -> int:
    from .scenarios import ConfigError, load_scenario, run

    try:
        cfg = load_scenario(args.scenario, config_file=args.config, settings=args.set)
    except ConfigError as exc:
        return _err(str(exc))
    res = run(cfg)
    if args.plots:
        try:
            _write_plots(res, args.plots)
        except ImportError:
            return _err("--plots needs matplotlib: pip install 'lagmpc[plot]'")
    if args.json:
        print(json.dumps(_simulate_json(res)))
    else:
        m = res.metrics
        print(f"{cfg['name']} on the {cfg['plant']} plant: {res.result.message}")
        for name in ("rmse", "mae", "mean_error", "max_error", "rmse_steady"):
            vals = ", ".join(f"{v:.4g}" for v in getattr(m, name))
            print(f"  {name:<12} [x, y, z] m: {vals}")
        print(f"  QP non-converged: {m.qp_nonconverged}, fallbacks: {m.fallbacks}, "
              f"max bound violation: {m.max_violation:.2e}, "
              f"controller median {m.solve_time_median_us:.0f} us")
    return 0 if res.result.success else 1


def cmd_report(args: argparse.Namespace) -> int:
    from .paper.report import report_markdown, run_report, write_report
    from .scenarios import ConfigError

    try:
        runs = run_report(settings=tuple(args.set), progress=None if args.quiet else _progress)
    except ConfigError as exc:
        return _err(str(exc))
    try:
        paths = write_report(runs, args.out, figures=not args.no_figures)
    except ImportError:
        return _err("figures need matplotlib: pip install 'lagmpc[plot]' (or use --no-figures)")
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
    data = run_bench(quick=args.quick, progress=None if args.json else _progress)
    if args.json:
        print(json.dumps(data))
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
            return _err(str(exc))
        print("built " + ", ".join(str(p) for p in paths))
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenarios import list_scenarios

    items = list_scenarios()
    width = max(map(len, items))
    for name, desc in items.items():
        print(f"{name:<{width}}  {desc}")
    return 0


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
    b.set_defaults(func=cmd_bench)

    cg = sub.add_parser("codegen", help="generate the C99 code of a scenario's online step",
                        description="Write a self-contained C99 library (header, step, data, "
                                    "README, example main.c, replay harness) of the scenario's "
                                    "controller step.")
    cg.add_argument("scenario", nargs="?", help="scenario name (see 'lagmpc scenarios')")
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

    ls = sub.add_parser("scenarios", help="list the shipped scenarios")
    ls.set_defaults(func=cmd_scenarios)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lagmpc`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

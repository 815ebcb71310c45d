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

"""Tracking report on the scenarios where constraints bind: constrained MPC against baselines.

Controllers, all on the nonlinear plant with the paper's Table 2 design:

* ``mpc`` -- the constrained Laguerre MPC (hard ``u``/``Delta u`` bounds, soft tilt limit),
  set-point mode as in the paper;
* ``mpc-preview`` -- the same with reference preview over the horizon;
* ``clipped`` -- the unconstrained Laguerre MPC, input clipped to the bounds;
* ``lqr`` -- the velocity-form DLQR with the same weights, input clipped.
"""

from __future__ import annotations

import argparse
import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lagmpc.sim.metrics import finite_or_none

from ..scenarios import ConfigError, ScenarioRun, load_scenario, run
from .base import Progress, Results, Study
from .designs import reference_step

__all__ = ["CONTROLLERS", "SCENARIOS", "STUDY", "report_markdown", "report_results",
           "robustness_section", "rotorpy_baseline_section", "run_report"]

SCENARIOS = ("fast-circle", "figure-eight", "steps", "fast-helix")
CONTROLLERS: dict[str, list[str]] = {
    "mpc": [],
    "mpc-preview": ["controller.preview=true"],
    "clipped": ["controller.kind='clipped'"],
    "lqr": ["controller.kind='lqr'"],
}


def run_report(*, settings: tuple[str, ...] = (), scenarios: tuple[str, ...] = SCENARIOS,
               progress: Callable[[str], None] | None = None,
               step_progress: Callable[[int, int], None] | None = None
               ) -> dict[tuple[str, str], ScenarioRun]:
    """Run every scenario with every controller."""
    runs = {}
    for sc in scenarios:
        for name, sets in CONTROLLERS.items():
            if progress is not None:
                progress(f"report: {sc} / {name}")
            runs[(sc, name)] = run(reference_step(load_scenario(
                sc, settings=(*sets, *settings), ignored="allow"), settings),
                progress=step_progress)
    return runs


def _row(r: ScenarioRun) -> dict[str, Any]:
    m = r.metrics
    ok = r.result.success
    return {
        "exit": r.result.exit_status.value,
        "rmse_steady": m.rmse_steady if ok else None,
        "max_error": m.max_error if ok else None,
        "max_tilt_deg": r.max_tilt_deg,
        "tilt_limit_deg": float(r.config["limits"]["tilt_deg"]),
        "tilt_excess_deg": r.tilt_excess_deg,
        "on_bounds_share": float(max(m.steps_on_bounds)) if m.steps_on_bounds else 0.0,
        "qp_nonconverged": m.qp_nonconverged,
        "fallbacks": m.fallbacks,
        "max_slack": m.max_slack,
        "u_violation": m.max_violation,
        "t_end": float(r.result.t[-1]),
    }


def report_markdown(runs: dict[tuple[str, str], ScenarioRun]) -> str:
    """The report table."""
    lines = [
        "| scenario | controller | outcome | RMSE after transient x / y / z [m] "
        "| max abs e x / y / z [m] | max tilt [°] | time on an input bound | QP non-conv. "
        "| max soft slack | max u/Δu violation |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (sc, name), r in runs.items():
        row = _row(r)
        if row["rmse_steady"] is None:
            rmse = maxe = "–"
            outcome = f"{row['exit']} at t = {row['t_end']:.1f} s"
        else:
            rmse = " / ".join(f"{v:.3g}" for v in row["rmse_steady"])
            maxe = " / ".join(f"{v:.3g}" for v in row["max_error"])
            outcome = "completed"
        lines.append(
            f"| {sc} | {name} | {outcome} | {rmse} | {maxe} | {row['max_tilt_deg']:.1f} "
            f"| {row['on_bounds_share']:.0%} | {row['qp_nonconverged']} "
            f"| {row['max_slack']:.2g} | {row['u_violation']:.1e} |")
    return "\n".join(lines) + "\n"


def rotorpy_baseline_section(rows: Any) -> str:
    """The SE3Control table (:func:`~lagmpc_quadrotor.studies.rotorpy_baseline.run_baseline`
    rows, or the JSON list ``lagmpc rotorpy-baseline`` writes to ``rotorpy_baseline.json``)
    as a section appended to the report."""
    from .rotorpy_baseline import BaselineRow, baseline_markdown, baseline_rows_from_json

    rows = list(rows)
    if rows and not isinstance(rows[0], BaselineRow):
        rows = baseline_rows_from_json(rows)
    return ("\n### In RotorPy: SE3Control beside our designs\n\n"
            "`lagmpc rotorpy-baseline` (RotorPy's geometric controller at 100 Hz with trajectory "
            "feedforward; our designs at their own rates; motor lag, drag + wind).\n\n"
            + baseline_markdown(rows) + "\n")


def robustness_section(rows: Any) -> str:
    """The robustness table (:func:`~lagmpc_quadrotor.studies.robustness.run_robustness` runs,
    or the JSON rows ``lagmpc robustness`` writes to ``robustness.json``) as a section
    appended to the report."""
    from .robustness import robustness_markdown

    return ("\n### Robustness: each design on the realistic scenarios\n\n"
            "`lagmpc robustness` (nonlinear plant; 60 ms motor lag, one sample of delay, "
            "+20 % mass, +30 % inertia, wind with drag and Dryden gusts, sensor noise and the "
            "Kalman filter, 15° tilt limits).\n\n" + robustness_markdown(rows))


def _figure(runs: dict[tuple[str, str], ScenarioRun], sc: str) -> Any:
    """Horizontal track and tilt of every controller on scenario ``sc``."""
    from ..plotting import _plt

    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    first = True
    lim = 0.0
    for (s, name), r in runs.items():
        if s != sc:
            continue
        res = r.result
        if first:
            ax1.plot(res.reference[:, 0], res.reference[:, 1], "k--", lw=1.4,
                     label="reference", zorder=5)
            first = False
        ax1.plot(res.outputs[:, 0], res.outputs[:, 1], lw=1.0, label=name)
        tilt = np.rad2deg(np.max(np.abs(res.states[:, 6:8]), axis=1))
        ax2.plot(res.t, tilt, lw=1.0, label=name)
        lim = float(r.config["limits"]["tilt_deg"])
    ax2.axhline(lim, color="r", ls="--", lw=1.0, label="tilt limit")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("y [m]")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.legend(fontsize=8)
    ax1.set_title(f"{sc}: horizontal track")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("max(|roll|, |pitch|) [°]")
    ax2.set_ylim(0, max(3 * lim, 10))
    ax2.legend(fontsize=8)
    ax2.set_title("tilt")
    fig.tight_layout()
    return fig


def report_results(runs: dict[tuple[str, str], ScenarioRun], appendix: str = "") -> Results:
    """``report.md`` (the table, then ``appendix``, e.g. :func:`rotorpy_baseline_section`),
    ``report.json`` and one figure per scenario."""
    data = {f"{sc}/{name}": _row(r) for (sc, name), r in runs.items()}
    text = report_markdown(runs) + appendix
    scenarios = list(dict.fromkeys(sc for sc, _ in runs))
    return Results(
        text=text,
        files={"report.md": text,
               "report.json": json.dumps(finite_or_none(data), indent=2, allow_nan=False)
               + "\n"},
        figures={f"report_{sc}.png": functools.partial(_figure, runs, sc) for sc in scenarios},
        notes=tuple(dict.fromkeys(n for r in runs.values() for n in r.metrics.notes)),
        dpi=100)


def _section(args: argparse.Namespace, option: str, render: Callable[[Any], str],
             fly: Callable[[], Any]) -> str:
    """A section appended by ``OPTION`` (fly it) or ``OPTION-json FILE`` (the JSON rows an
    earlier ``lagmpc NAME --out DIR`` wrote to ``NAME.json``), rendered by ``render(rows)``;
    "" without either."""
    name = option.lstrip("-")
    flag = getattr(args, name.replace("-", "_"), False)
    path = getattr(args, name.replace("-", "_") + "_json", None)
    if path:
        try:
            return render(json.loads(Path(path).read_text()))
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise ConfigError(f"{option}-json {path}: cannot read a "
                              f"{name.replace('-', '_')}.json written by 'lagmpc {name}' "
                              f"({exc})") from exc
    return render(fly()) if flag else ""


def _check(args: argparse.Namespace) -> None:
    for option in ("--robustness", "--rotorpy-baseline"):
        key = option.lstrip("-").replace("-", "_")
        if getattr(args, key) and getattr(args, key + "_json"):
            raise ConfigError(f"give {option} (fly it) or {option}-json FILE (reuse)")
    if args.rotorpy_baseline:
        try:
            import rotorpy  # noqa: F401
        except ImportError as exc:
            raise ConfigError("--rotorpy-baseline needs RotorPy: pip install "
                              "'lagmpc[rotorpy]'") from exc


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    from .robustness import run_robustness
    from .rotorpy_baseline import run_baseline

    appendix = _section(args, "--robustness", robustness_section,
                        lambda: run_robustness(settings=tuple(args.set),
                                               progress=progress.message))
    appendix += _section(args, "--rotorpy-baseline", rotorpy_baseline_section,
                         lambda: run_baseline(progress=progress.message))
    runs = run_report(settings=tuple(args.set), progress=progress.message,
                      step_progress=progress.steps)
    return report_results(runs, appendix)


def _arguments(rp: argparse.ArgumentParser) -> None:
    rp.add_argument("--robustness", action="store_true",
                    help="also fly the robustness table (every design on the realistic "
                         "scenarios, ~2 min) and append it to report.md")
    rp.add_argument("--robustness-json", metavar="FILE",
                    help="append the robustness table from FILE (the robustness.json of an "
                         "earlier 'lagmpc robustness --out DIR')")
    rp.add_argument("--rotorpy-baseline", action="store_true",
                    help="also fly the SE3Control table in RotorPy (slow, ~20 min; needs "
                         "lagmpc[rotorpy]) and append it to report.md")
    rp.add_argument("--rotorpy-baseline-json", metavar="FILE",
                    help="append the SE3Control table from FILE (the rotorpy_baseline.json "
                         "of an earlier 'lagmpc rotorpy-baseline --out DIR')")


STUDY = Study(
    name="report", help="constrained MPC against baselines where limits bind",
    description="Run the binding scenarios with the constrained MPC (with and without "
                "preview), the clipped unconstrained MPC and a clipped LQR; write report.md, "
                "report.json, figures.",
    add_arguments=_arguments, run=_run, check=_check)
"""The study: ``lagmpc report``."""

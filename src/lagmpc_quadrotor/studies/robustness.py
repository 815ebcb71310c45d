"""Robustness table: each design on each realistic scenario (nonlinear plant).

Designs are settings over the scenario (:data:`DESIGNS`); the realistic scenarios carry the
vehicle (motor lag, plant delay, mass/inertia mismatch), the disturbances (wind with drag,
Dryden gusts), the sensors and the Kalman filter. Per cell: completed?, steady RMSE per
axis, max true tilt (angle of body z from vertical), soft-constraint slack, hard input-bound
violation, QP non-convergences.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from typing import Any

from ..scenarios import ScenarioRun, load_scenario, run
from .base import Progress, Results, Study
from .designs import ROBUST, ROBUSTNESS_DESIGNS, reference_step

__all__ = ["DESIGNS", "ROBUST", "SCENARIOS", "STUDY", "robustness_markdown", "robustness_rows",
           "run_robustness"]

SCENARIOS = ("realistic-circle", "realistic-figure-eight", "realistic-fast-circle",
             "gusty-hover")
DESIGNS = ROBUSTNESS_DESIGNS
"""Designs of the table (:data:`.designs.ROBUSTNESS_DESIGNS`)."""


def run_robustness(*, scenarios: Sequence[str] = SCENARIOS,
                   designs: dict[str, list[str]] | None = None, settings: Sequence[str] = (),
                   progress: Callable[[str], None] | None = None
                   ) -> dict[tuple[str, str], ScenarioRun]:
    """Run every design on every scenario."""
    designs = DESIGNS if designs is None else designs
    out = {}
    for sc in scenarios:
        for name, sets in designs.items():
            if progress is not None:
                progress(f"robustness: {sc} / {name}")
            cfg = load_scenario(sc, settings=(*sets, *settings))
            out[(sc, name)] = run(reference_step(cfg, settings))
    return out


def _cell(r: ScenarioRun) -> dict[str, Any]:
    m = r.metrics
    ok = r.result.success
    return {"completed": ok, "message": r.result.message,
            "rmse_steady": m.rmse_steady if ok else None,
            "max_true_tilt_deg": r.max_true_tilt_deg, "max_slack": m.max_slack,
            "u_violation": m.max_violation, "qp_nonconverged": m.qp_nonconverged,
            "fallbacks": m.fallbacks}


def robustness_rows(runs: dict[tuple[str, str], ScenarioRun]) -> list[dict[str, Any]]:
    """JSON-ready rows."""
    return [{"scenario": sc, "design": d, **_cell(r)} for (sc, d), r in runs.items()]


def robustness_markdown(runs: dict[tuple[str, str], ScenarioRun] | Sequence[dict[str, Any]]
                        ) -> str:
    """The table as printed by ``lagmpc robustness``, from the runs or from their
    :func:`robustness_rows` (e.g. read back from ``robustness.json``)."""
    rows = robustness_rows(runs) if isinstance(runs, dict) else list(runs)
    lines = ["| scenario | design | completed? | steady RMSE x / y / z [cm] | max true tilt [°] "
             "| max soft slack | max u/Δu violation | QP non-conv. |",
             "|---|---|---|---|---|---|---|---|"]
    for c in rows:
        if c["completed"] and c["rmse_steady"] is None:
            done, rmse = "yes", "no steady window"
        elif c["completed"]:
            done = "yes"
            rmse = " / ".join(f"{100 * v:.2f}" for v in c["rmse_steady"])
        else:
            done = f"no: {c['message']}"
            rmse = "–"
        lines.append(f"| {c['scenario']} | {c['design']} | {done} | {rmse} | "
                     f"{c['max_true_tilt_deg']:.1f} | {c['max_slack']:.3g} | "
                     f"{c['u_violation']:.2g} | {c['qp_nonconverged']} |")
    return "\n".join(lines) + "\n"


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    runs = run_robustness(scenarios=tuple(args.scenario or SCENARIOS), settings=tuple(args.set),
                          progress=progress.message)
    text = robustness_markdown(runs)
    return Results(text=text, files={"robustness.md": text,
                                     "robustness.json": json.dumps(robustness_rows(runs),
                                                                   indent=1)})


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", action="append", metavar="NAME",
                        help="only this scenario (repeatable)")


STUDY = Study(
    name="robustness", help="designs x realistic scenarios on the nonlinear plant",
    description="Run the paper, actuator-aware and fast-rate designs on the realistic "
                "scenarios (lag, delay, mismatch, wind, gusts, noise, Kalman filter); writes "
                "robustness.md/json.",
    add_arguments=_arguments, run=_run, figures=False)
"""The study: ``lagmpc robustness``."""

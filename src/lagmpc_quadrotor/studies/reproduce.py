"""The seed paper's experiments (Sec. 4, Table 3), run on the linear and the nonlinear plant."""

from __future__ import annotations

import argparse
import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from lagmpc.sim.metrics import finite_or_none

from ..scenarios import ConfigError, ScenarioRun, load_scenario, run
from ..scenarios.config import setting_keys
from .base import Progress, Results, Study
from .designs import reference_step

__all__ = ["PAPER_TABLE3", "STUDY", "Reproduction", "reproduction_results", "run_reproduction",
           "table3_markdown"]

PAPER_TABLE3: dict[str, dict[str, list[float]]] = {
    "paper-circle": {"mae": [3.4e-3, 6.6e-3, 5.9e-4], "rmse": [1.456e-1, 1.418e-1, 1e-2]},
    "paper-helix": {"mae": [3.4e-3, 6.6e-3, 1.159e-1], "rmse": [1.456e-1, 1.418e-1, 1.6e-1]},
}
"""Table 3 of the seed paper, per axis x, y, z, in metres."""

SCENARIOS = ("paper-circle", "paper-helix")
PLANTS = ("linear", "nonlinear")


@dataclass(frozen=True)
class Reproduction:
    """Runs keyed by ``(scenario, plant)``."""

    runs: dict[tuple[str, str], ScenarioRun]


def run_reproduction(*, settings: tuple[str, ...] = (),
                     progress: Callable[[str], None] | None = None,
                     step_progress: Callable[[int, int], None] | None = None) -> Reproduction:
    """Run both paper scenarios on both plants with Table 2's settings (plus ``settings``).

    Raises
    ------
    ConfigError
        For an invalid setting, or a ``plant`` setting (both plants are always run).
    """
    if "plant" in setting_keys(settings):
        raise ConfigError("Key 'plant' cannot be set here: reproduce runs both the linear and "
                          "the nonlinear plant (use lagmpc simulate --set plant=... for one)")
    runs = {}
    for sc in SCENARIOS:
        for plant in PLANTS:
            if progress is not None:
                progress(f"running {sc} on the {plant} plant")
            cfg = reference_step(load_scenario(sc, settings=(*settings, f"plant={plant!r}")),
                                 settings)
            runs[(sc, plant)] = run(cfg, progress=step_progress)
    return Reproduction(runs)


def _f(v: float | None) -> str:
    """A table cell; "–" for a metric that could not be computed."""
    if v is None or not math.isfinite(v):
        return "–"
    return f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def _at(v: list[float] | None, i: int) -> float | None:
    return None if v is None else v[i]


def table3_markdown(rep: Reproduction) -> str:
    """Table 3 side by side with ours: per trajectory and axis, paper vs linear / nonlinear."""
    lines = [
        "| Trajectory | Axis | Paper \"MAE\" | MAE (lin / nl) | abs(mean e) (lin / nl) "
        "| Paper RMSE | RMSE (lin / nl) | RMSE, t ≥ 20 s (lin / nl) | max abs e (lin / nl) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for sc in SCENARIOS:
        lin, nl = rep.runs[(sc, "linear")].metrics, rep.runs[(sc, "nonlinear")].metrics
        paper = PAPER_TABLE3[sc]
        for i, axis in enumerate(("x", "y", "z")):
            def pair(name: str, i: int = i, lin: Any = lin, nl: Any = nl) -> str:
                return f"{_f(_at(getattr(lin, name), i))} / {_f(_at(getattr(nl, name), i))}"
            lines.append(
                f"| {sc.removeprefix('paper-')} | {axis} | {_f(paper['mae'][i])} | {pair('mae')} "
                f"| {pair('mean_error')} | {_f(paper['rmse'][i])} | {pair('rmse')} "
                f"| {pair('rmse_steady')} | {pair('max_error')} |")
    lines.append("")
    lines.append(implied_lag_markdown(rep))
    lines.append("| Run | QP non-converged | fallbacks | steps with active constraints "
                 "| max bound violation | closest Δu margin (input units) | rotor saturation "
                 "| controller median / p99 [µs] |")
    lines.append("|---|---|---|---|---|---|---|---|")
    for (sc, plant), r in rep.runs.items():
        m = r.metrics
        margin = min(min(m.du_margin_low), min(m.du_margin_high))
        share = "–" if m.active_steps_share is None else f"{m.active_steps_share:.0%}"
        med, p99 = (("–" if v is None else f"{v:.0f}")
                    for v in (m.solve_time_median_us, m.solve_time_p99_us))
        lines.append(
            f"| {sc} / {plant} | {m.qp_nonconverged} | {m.fallbacks} "
            f"| {share} | {m.max_violation:.1e} | {_f(margin)} "
            f"| {m.saturated_steps} | {med} / {p99} |")
    return "\n".join(lines) + "\n"


def implied_lags(rep: Reproduction) -> dict[str, dict[str, float | None]]:
    """The time lag (s) that explains a tracking error, for the paper's numbers and ours.

    A pure lag ``tau`` on the circle ``R (cos wt, sin wt)`` leaves a sinusoidal error of
    amplitude ``2 R sin(w tau / 2)``, i.e. an RMSE of ``sqrt(2) R sin(w tau / 2)`` per axis;
    on the helix ramp ``z = c t`` it leaves a constant error ``c tau``. Ours uses the RMSE
    after the transient (``t >= 20 s``) and ``|mean e_z|``; the paper's uses its Table 3.
    """
    out: dict[str, dict[str, float | None]] = {}
    for sc in SCENARIOS:
        traj = rep.runs[(sc, "nonlinear")].trajectory
        R, w = traj.radius, traj.omega  # type: ignore[attr-defined]

        def lag_xy(rmse: float | None, R: float = R, w: float = w) -> float | None:
            if rmse is None:
                return None
            return 2.0 * math.asin(min(1.0, rmse / (math.sqrt(2.0) * R))) / w

        m = rep.runs[(sc, "nonlinear")].metrics
        paper = PAPER_TABLE3[sc]
        row = {"paper_x": lag_xy(paper["rmse"][0]), "paper_y": lag_xy(paper["rmse"][1]),
               "ours_x": lag_xy(_at(m.rmse_steady, 0)), "ours_y": lag_xy(_at(m.rmse_steady, 1))}
        c = traj.climb_rate  # type: ignore[attr-defined]
        if c:
            row["paper_z"] = paper["mae"][2] / c
            ez = _at(m.mean_error, 2)
            row["ours_z"] = None if ez is None else ez / c
        out[sc] = row
    return out


def implied_lag_markdown(rep: Reproduction) -> str:
    """A table of :func:`implied_lags`."""
    lines = ["| Implied time lag [s] | x (paper / ours) | y (paper / ours) | z (paper / ours) |",
             "|---|---|---|---|"]
    for sc, row in implied_lags(rep).items():
        def g(v: float | None) -> str:
            return "–" if v is None else f"{v:.2f}"
        z = (f"{g(row['paper_z'])} / {g(row['ours_z'])}" if "paper_z" in row else "–")
        lines.append(f"| {sc} | {g(row['paper_x'])} / {g(row['ours_x'])} "
                     f"| {g(row['paper_y'])} / {g(row['ours_y'])} | {z} |")
    return "\n".join(lines) + "\n"


def metrics_json(rep: Reproduction) -> dict[str, Any]:
    """All metrics, with the paper's Table 3 alongside."""
    return {
        "paper_table3": PAPER_TABLE3,
        "implied_lag_s": implied_lags(rep),
        "runs": {f"{sc}/{plant}": {"scenario": sc, "plant": plant,
                                   "metrics": r.metrics.to_dict(),
                                   "exit_status": r.result.exit_status.value}
                 for (sc, plant), r in rep.runs.items()},
    }


def reproduction_results(rep: Reproduction) -> Results:
    """``table3.md``, ``headline.md`` (the side-by-side table alone, the README's), and
    ``metrics.json``; the figures of the nonlinear runs (Figs. 3-5) and the tracking error."""
    table = table3_markdown(rep)
    files = {"table3.md": table, "headline.md": table.split("\n\n", 1)[0] + "\n",
             "metrics.json": json.dumps(finite_or_none(metrics_json(rep)), indent=2,
                                        allow_nan=False) + "\n"}
    failed = tuple(f"{sc}/{plant}" for (sc, plant), r in rep.runs.items()
                   if not r.result.success)
    notes = tuple(dict.fromkeys(n for r in rep.runs.values() for n in r.metrics.notes))
    return Results(text=table, files=files, figures=_figures(rep), notes=notes, failed=failed)


def _figures(rep: Reproduction) -> dict[str, Callable[[], Any]]:
    from ..plotting import plot_thrust, plot_torques, plot_track_3d, plot_tracking_error

    figs: dict[str, Callable[[], Any]] = {}
    for sc in SCENARIOS:
        r = rep.runs[(sc, "nonlinear")]
        short = sc.removeprefix("paper-")
        figs[f"fig3_{short}_3d.png"] = functools.partial(
            plot_track_3d, r.result, title=f"{sc}, nonlinear plant (Fig. 3)")
        figs[f"fig4_{short}_torques.png"] = functools.partial(
            plot_torques, r.result, r.bounds, title=f"{sc}, nonlinear plant (Fig. 4)")
        figs[f"fig5_{short}_thrust.png"] = functools.partial(
            plot_thrust, r.result, r.bounds, title=f"{sc}, nonlinear plant (Fig. 5)")
    figs["tracking_error.png"] = functools.partial(
        plot_tracking_error, {f"{sc} / {plant}": r.result for (sc, plant), r in rep.runs.items()},
        title="Tracking error r - y, Table 2 settings")
    return figs


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    return reproduction_results(run_reproduction(settings=tuple(args.set),
                                                 progress=progress.message,
                                                 step_progress=progress.steps))


STUDY = Study(
    name="reproduce", help="run the seed paper's experiments and write Table 3",
    description="Run paper-circle and paper-helix with Table 2's settings on the linear and "
                "the nonlinear plant; write table3.md, metrics.json and the figures.",
    add_arguments=lambda parser: None, run=_run,
    readme_blocks={"table3": "headline.md"})
"""The study: ``lagmpc reproduce``."""

"""Markdown of the stress study: per-experiment matrices, the detail tables and the targets
(the README's headline table is :mod:`.headline`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .controllers import ROBUST, label
from .summary import Points
from .targets import TargetCheck

__all__ = ["INFORMATION", "detail_markdown", "json_ready", "matrix_markdown",
           "targets_markdown"]

INFORMATION = ("All controllers get RotorPy's true state (position, velocity, attitude, body "
               "rates) and the rotor speeds in it, which carry the benchmark's motor noise "
               "(ESC telemetry); no sensor noise and no estimator.")
"""What every table's controllers are given."""


def _cm(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{100 * v:.1f}"


def _axis_label(points: Points, experiment: str) -> str:
    e = points.grid.experiment(experiment)
    return f"{e.label}{f' [{e.unit}]' if e.unit else ''}"


def matrix_markdown(points: Points, experiment: str, trajectory: str) -> str:
    """Rows: controllers; columns: the intensities; cells: ``successes/trials`` and the mean
    steady RMSE over the successful trials (cm)."""
    exp = points.grid.experiment(experiment)
    xs = [x for x in exp.intensities
          if any(points.get(experiment, trajectory, c, x) for c in points.controllers())]
    if experiment == "tilt":
        xs = sorted({x for c in points.controllers()
                     for x, _ in points.axis("tilt", trajectory, c)})
    if not xs:
        return ""
    head = (f"| {trajectory} \\ {_axis_label(points, experiment)} | "
            + " | ".join(f"{x:g}" for x in xs) + " |")
    lines = [head, "|---|" + "---|" * len(xs)]
    for c in points.controllers():
        cells = []
        for x in xs:
            p = points.get(experiment, trajectory, c, x)
            if p is None:
                cells.append("")
                continue
            cell = f"{p.successes}/{p.trials}"
            if p.successes:
                cell += f" · {_cm(p.means['rmse_steady'])}"
            cells.append(f"**{cell}**" if c == ROBUST else cell)
        if any(cells):
            lines.append(f"| {label(c)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def detail_markdown(points: Points, experiment: str) -> str:
    """One line per point of ``experiment`` with every score (means over successes)."""
    exp = points.grid.experiment(experiment)
    lines = [f"| trajectory | controller | {_axis_label(points, experiment)} | success | "
             "RMSE whole [cm] | RMSE steady [cm] | max tilt [°] | effort [N] | model error "
             "steady / max [g] | failures |", "|---|---|---|---|---|---|---|---|---|---|"]
    for tr in exp.trajectories:
        for c in points.controllers():
            for x, p in points.axis(experiment, tr, c):
                m = p.means
                fails = "; ".join(sorted({f.split(" at t = ")[0] for f in p.failures}))
                lines.append(
                    f"| {tr} | {label(c)} | {x:g} | {p.successes}/{p.trials} | "
                    f"{_cm(m['rmse'])} | {_cm(m['rmse_steady'])} | "
                    f"{m['max_tilt_deg']:.1f} | {m['effort_N']:.2f} | "
                    f"{m['model_error']:.3f} / {m['model_error_max']:.3f} | {fails} |")
    return "\n".join(lines).replace("| nan |", "| – |").replace("nan / nan", "–") + "\n"


def targets_markdown(checks: Sequence[TargetCheck]) -> str:
    """The targets with their verdicts and measured figures."""
    verdict = {True: "met", False: "**not met**", None: "reported"}
    lines = ["| target | verdict | measured |", "|---|---|---|"]
    for t in checks:
        lines.append(f"| {t.name} | {verdict[t.met]} | {t.summary} |")
    return "\n".join(lines) + "\n"


def json_ready(obj: Any) -> Any:
    """NaN and inf -> None, tuples -> lists, float keys -> str, recursively."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj

"""Figures of the stress study: success rate and RMSE against intensity, one curve per
controller (baselines dashed, our designs solid), and the start-up against the tilt limit.

Each function takes the per-point statistics, draws on new axes and returns the figure.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .controllers import BASELINES, LABELS, ROBUST, label
from .summary import Points
from .targets import startup

__all__ = ["experiment_figure", "startup_figure"]


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise ImportError("Plotting needs matplotlib: pip install 'lagmpc[plot]'") from exc
    return plt


def _style(c: str) -> dict[str, Any]:
    if c in BASELINES:
        return {"ls": "--", "marker": "s", "ms": 3, "lw": 1.2}
    return {"ls": "-", "marker": "o", "ms": 3, "lw": 2.4 if c == ROBUST else 1.2}


def experiment_figure(points: Points, experiment: str) -> Any:
    """Two rows (success rate; mean steady RMSE over successful trials, log scale) by one
    column per trajectory of ``experiment``."""
    plt = _plt()
    exp = points.grid.experiment(experiment)
    trajs = [tr for tr in exp.trajectories
             if any(points.axis(experiment, tr, c) for c in points.controllers())]
    fig, axes = plt.subplots(2, max(1, len(trajs)), figsize=(4.2 * max(1, len(trajs)), 6.4),
                             sharex=True, squeeze=False)
    for j, tr in enumerate(trajs):
        for c in points.controllers():
            axis = points.axis(experiment, tr, c)
            if not axis:
                continue
            x = np.array([a for a, _ in axis])
            rate = np.array([100.0 * p.success_rate for _, p in axis])
            err = np.array([p.means["rmse_steady"] for _, p in axis])
            axes[0, j].plot(x, rate, label=label(c), **_style(c))
            ok = np.isfinite(err)
            axes[1, j].plot(x[ok], 100.0 * err[ok], **_style(c))
        axes[0, j].set_title(tr)
        axes[0, j].set_ylim(-5, 105)
        axes[1, j].set_yscale("log")
        axes[1, j].set_xlabel(f"{exp.label}{f' [{exp.unit}]' if exp.unit else ''}")
        axes[0, j].grid(alpha=0.3)
        axes[1, j].grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("success rate [%]")
    axes[1, 0].set_ylabel("steady RMSE, successful trials [cm]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.suptitle(f"Stress: {experiment}")
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    return fig


def startup_figure(points: Points, own_limit: float) -> Any:
    """The circle from rest: the robust design's whole-trial RMSE against its tilt limit
    (and its measured peak tilt), each baseline at its own peak tilt."""
    plt = _plt()
    s = startup(points, own_limit)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ours = s["ours"]
    if ours:
        lim = np.array(list(ours))
        peak = np.array([v["peak_tilt_deg"] for v in ours.values()])
        rmse = np.array([v["rmse"] for v in ours.values()])
        ok = np.isfinite(rmse)
        ax.plot(peak[ok], 100 * rmse[ok], "-o", lw=2.4, label=f"{LABELS[ROBUST]} (at its peak "
                "tilt; labels: its limit)")
        for a, b, c in zip(peak[ok], rmse[ok], lim[ok], strict=True):
            ax.annotate(f"{c:g}°", (a, 100 * b), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
    for b, v in s["baselines"].items():
        if math.isfinite(v["rmse"]):
            ax.plot([v["peak_tilt_deg"]], [100 * v["rmse"]], "s", ms=7, label=LABELS[b])
    ax.set_xlabel("peak tilt in the trial [deg]")
    ax.set_ylabel("whole-trial RMSE [cm]")
    ax.set_title("Benchmark circle from rest (2.5 m/s, rotors stopped)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig

"""Figures of campaign records (matplotlib, the ``plot`` extra). Functions return figures;
they write nothing."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["plot_error_vs_parameters", "plot_failure_region", "plot_histograms",
           "plot_pareto"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _grid(n: int) -> tuple[int, int]:
    c = min(3, max(1, n))
    return math.ceil(n / c), c


def plot_histograms(cols: Mapping[str, np.ndarray], metrics: Sequence[str], *,
                    title: str = "") -> Any:
    """One histogram per metric over the completed runs."""
    plt = _plt()
    ok = np.asarray(cols["completed"], dtype=bool)
    r, c = _grid(len(metrics))
    fig, axes = plt.subplots(r, c, figsize=(4 * c, 3 * r), squeeze=False)
    for ax, name in zip(axes.flat, metrics, strict=False):
        v = np.asarray(cols[name], dtype=float)[ok]
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(40, max(5, int(np.sqrt(v.size)) + 1)) if v.size else 5,
                color="C0", alpha=0.8)
        ax.set_xlabel(name)
        ax.set_ylabel("runs")
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.suptitle(title or f"Metrics over {int(ok.sum())} completed runs")
    fig.tight_layout()
    return fig


def plot_error_vs_parameters(cols: Mapping[str, np.ndarray], error: str,
                             params: Sequence[str], *, title: str = "") -> Any:
    """``error`` against each drawn parameter; failed runs marked at the top edge."""
    plt = _plt()
    ok = np.asarray(cols["completed"], dtype=bool)
    e = np.asarray(cols[error], dtype=float)
    r, c = _grid(len(params))
    fig, axes = plt.subplots(r, c, figsize=(4 * c, 3 * r), squeeze=False)
    top = np.nanmax(e[ok]) if ok.any() and np.isfinite(e[ok]).any() else 1.0
    for ax, p in zip(axes.flat, params, strict=False):
        x = np.asarray(cols[f"param:{p}"], dtype=float)
        ax.scatter(x[ok], e[ok], s=8, alpha=0.6, label="completed")
        if (~ok).any():
            ax.scatter(x[~ok], np.full((~ok).sum(), top * 1.05), marker="x", color="C3",
                       s=14, label="failed")
        ax.set_xlabel(p)
        ax.set_ylabel(error)
    for ax in list(axes.flat)[len(params):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize="small")
    fig.suptitle(title or f"{error} against the drawn parameters")
    fig.tight_layout()
    return fig


def plot_failure_region(cols: Mapping[str, np.ndarray], params: Sequence[str], *,
                        title: str = "") -> Any:
    """Completed and failed runs in the plane of the first two drawn parameters (or against
    the run index when one parameter was drawn)."""
    plt = _plt()
    ok = np.asarray(cols["completed"], dtype=bool)
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    if len(params) >= 2:
        x = np.asarray(cols[f"param:{params[0]}"], dtype=float)
        y = np.asarray(cols[f"param:{params[1]}"], dtype=float)
        ax.set_xlabel(params[0])
        ax.set_ylabel(params[1])
    else:
        x = np.asarray(cols[f"param:{params[0]}"], dtype=float)
        y = np.asarray(cols["run"], dtype=float)
        ax.set_xlabel(params[0])
        ax.set_ylabel("run")
    ax.scatter(x[ok], y[ok], s=8, alpha=0.5, label=f"completed ({int(ok.sum())})")
    ax.scatter(x[~ok], y[~ok], s=18, marker="x", color="C3",
               label=f"failed ({int((~ok).sum())})")
    ax.legend(fontsize="small")
    ax.set_title(title or "Failure region")
    fig.tight_layout()
    return fig


def plot_pareto(rows: Sequence[Mapping[str, Any]], front: Sequence[int], *, error: str,
                cost: str, label: Any = None, title: str = "") -> Any:
    """Design points: median ``cost`` (x) against median ``error`` (y), coloured by failure
    rate; the Pareto front (all three minimised) joined and labelled."""
    plt = _plt()
    x = np.array([float(r[cost]) for r in rows])
    y = np.array([float(r[error]) for r in rows])
    f = np.array([float(r["failure_rate"]) for r in rows])
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    sc = ax.scatter(x, y, c=f, cmap="viridis_r", vmin=0, vmax=max(0.1, float(f.max())), s=30,
                    edgecolors="k", linewidths=0.3)
    fig.colorbar(sc, ax=ax, label="failure rate")
    fr = sorted(front, key=lambda i: x[i])
    ax.plot(x[fr], y[fr], "-", color="C3", lw=1, label="Pareto front")
    for i in fr:
        ax.annotate(label(rows[i]) if label else str(rows[i]["point"]), (x[i], y[i]),
                    fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel(f"median {cost}")
    ax.set_ylabel(f"median {error} (completed runs)")
    ax.set_yscale("log")
    ax.legend(fontsize="small")
    ax.set_title(title or "Design points")
    fig.tight_layout()
    return fig

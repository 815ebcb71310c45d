"""From trial records to per-point statistics, frontiers, margins and the study's targets.

A *point* is ``(experiment, trajectory, controller, intensity)``; its statistics are over its
seeded trials (:class:`PointStats`). Averages of the scores are over the *successful* trials
only (as the benchmark's), so a point with no success has no RMSE. The nominal trials
(experiment ``nominal``) stand at the nominal intensity of every experiment.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .controllers import BASELINES, ROBUST
from .protocol import Grid

__all__ = ["PointStats", "Points", "frontier", "margin", "point_stats"]

_SCORES = ("rmse", "rmse_steady", "max_tilt_deg", "effort_N", "model_error", "model_error_max")


@dataclass(frozen=True)
class PointStats:
    """The statistics of one point over its trials.

    Attributes
    ----------
    experiment, trajectory, controller : str
    intensity : float
    trials, successes, errors : int
        Trials, successful trials, trials whose runner raised.
    means : dict
        Mean over the successful trials of each score (``rmse``, ``rmse_steady`` in m,
        ``max_tilt_deg``, ``effort_N``, ``model_error``, ``model_error_max``); NaN without a
        success.
    peak_tilt_deg : float
        Largest tilt over all the point's trials, deg.
    failures : tuple of str
        The messages of the failed trials.
    by_seed : dict
        Seed -> that trial's record.
    """

    experiment: str
    trajectory: str
    controller: str
    intensity: float
    trials: int
    successes: int
    errors: int
    means: dict[str, float]
    peak_tilt_deg: float
    failures: tuple[str, ...]
    by_seed: dict[int, dict[str, Any]] = field(repr=False)

    @property
    def success_rate(self) -> float:
        """Successful trials over trials, in [0, 1]."""
        return self.successes / self.trials if self.trials else math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (without the per-trial records)."""
        return {"experiment": self.experiment, "trajectory": self.trajectory,
                "controller": self.controller, "intensity": self.intensity,
                "trials": self.trials, "successes": self.successes, "errors": self.errors,
                "success_rate": self.success_rate, **self.means,
                "peak_tilt_deg": self.peak_tilt_deg, "failures": list(self.failures)}


Key = tuple[str, str, str, float]


def point_stats(records: Iterable[Mapping[str, Any]]) -> dict[Key, PointStats]:
    """Group trial records (campaign records, ``param:*`` columns) into :class:`PointStats`."""
    groups: dict[Key, list[Mapping[str, Any]]] = defaultdict(list)
    for r in records:
        key = (str(r["param:experiment"]), str(r["param:trajectory"]),
               str(r["param:controller"]), float(r["param:intensity"]))
        groups[key].append(r)
    out = {}
    for key, recs in groups.items():
        ok = [r for r in recs if bool(r.get("success", False))]
        means = {}
        for s in _SCORES:
            vals = [float(r[s]) for r in ok if r.get(s) is not None
                    and math.isfinite(float(r[s]))]
            means[s] = float(np.mean(vals)) if vals else math.nan
        tilts = [float(r["max_tilt_deg"]) for r in recs if r.get("max_tilt_deg") is not None]
        out[key] = PointStats(
            *key, trials=len(recs), successes=len(ok),
            errors=sum(1 for r in recs if r.get("status") == "error"), means=means,
            peak_tilt_deg=max(tilts) if tilts else math.nan,
            failures=tuple(str(r.get("message", "")) for r in recs
                           if not bool(r.get("success", False))),
            by_seed={int(r["seed"]): dict(r) for r in recs})
    return out


class Points:
    """Per-point statistics with the nominal trials placed on every experiment's axis.

    Parameters
    ----------
    stats : dict
        :func:`point_stats` of every campaign's records.
    grid : Grid
    """

    def __init__(self, stats: Mapping[Key, PointStats], grid: Grid) -> None:
        self.stats = dict(stats)
        self.grid = grid

    def get(self, experiment: str, trajectory: str, controller: str, intensity: float
            ) -> PointStats | None:
        """The point, or ``None`` when it was not flown."""
        exp = next((e for e in self.grid.experiments if e.name == experiment), None)
        if exp is not None and exp.nominal is not None and math.isclose(intensity, exp.nominal):
            return self.stats.get(("nominal", trajectory, controller, 0.0))
        return self.stats.get((experiment, trajectory, controller, float(intensity)))

    def controllers(self) -> list[str]:
        """The controllers present, in the roster's order (tilt variants after their
        design)."""
        from .controllers import CONTROLLERS

        have = {k[2] for k in self.stats}
        out: list[str] = []
        for c in CONTROLLERS:
            out.extend(n for n in sorted(have) if n == c or n.startswith(f"{c}@"))
        return out

    def axis(self, experiment: str, trajectory: str, controller: str
             ) -> list[tuple[float, PointStats]]:
        """``(intensity, stats)`` along the experiment's axis, the points that were flown."""
        exp = self.grid.experiment(experiment)
        xs = list(exp.intensities)
        if experiment == "tilt":
            xs = sorted({k[3] for k in self.stats if k[0] == "tilt" and k[1] == trajectory
                         and k[2] == controller})
        out = []
        for x in xs:
            p = self.get(experiment, trajectory, controller, x)
            if p is not None:
                out.append((float(x), p))
        return out


def frontier(axis: Sequence[tuple[float, PointStats]], nominal: float | None, *,
             upward: bool = True) -> float | None:
    """The largest (``upward``) or smallest intensity up to which, from ``nominal`` (or the
    axis' first point), every trial of every point succeeded; ``None`` if the first fails."""
    pts = sorted(axis, key=lambda a: a[0])
    if nominal is not None:
        pts = [a for a in pts if (a[0] >= nominal if upward else a[0] <= nominal)]
        if not upward:
            pts = pts[::-1]
    best = None
    for x, p in pts:
        if p.successes < p.trials or p.trials == 0:
            break
        best = x
    return best


def margin(points: Points, trajectory: str, controller: str) -> float | None:
    """The delay margin, ms: the largest delay up to which every trial succeeded."""
    return frontier(points.axis("delay", trajectory, controller), 0.0)


def best_baseline(points: Points, experiment: str, trajectory: str, intensity: float
                  ) -> tuple[str | None, float]:
    """The baseline with the highest success rate at a point (ties: the lower steady RMSE)
    and that rate."""
    best, rate, err = None, -1.0, math.inf
    for b in BASELINES:
        p = points.get(experiment, trajectory, b, intensity)
        if p is None:
            continue
        e = p.means["rmse_steady"] if math.isfinite(p.means["rmse_steady"]) else math.inf
        if p.success_rate > rate or (p.success_rate == rate and e < err):
            best, rate, err = b, p.success_rate, e
    return best, rate


def paired_steady(ours: PointStats, theirs: PointStats) -> tuple[int, float, float]:
    """``(n, ours, theirs)``: the mean steady RMSE (m) of both over the seeds where both
    succeeded (``n`` of them)."""
    seeds = [s for s, r in ours.by_seed.items() if r.get("success")
             and theirs.by_seed.get(s, {}).get("success")]
    if not seeds:
        return 0, math.nan, math.nan
    a = float(np.mean([ours.by_seed[s]["rmse_steady"] for s in seeds]))
    b = float(np.mean([theirs.by_seed[s]["rmse_steady"] for s in seeds]))
    return len(seeds), a, b


def robust_name() -> str:
    """The design the targets are about."""
    return ROBUST

"""The stress study's targets, evaluated on the per-point statistics
(:mod:`lagmpc_quadrotor.studies.stress.summary`).

Each :class:`TargetCheck` says whether a target is met (``None``: a reporting target, or not
measurable with the experiments run) with the measured figures behind it. "Best baseline" at
a point is the baseline with the highest success rate there (ties: the lower steady RMSE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .controllers import BASELINES, DESIGNS, LABELS, ROBUST, label, parse_controller
from .summary import Points, PointStats, best_baseline, frontier, margin, paired_steady

__all__ = ["ERROR_EXPERIMENTS", "FRONTIER_EXPERIMENTS", "SUCCESS_EXPERIMENTS", "TargetCheck",
           "evaluate", "speed_limits", "startup"]

SUCCESS_EXPERIMENTS = ("wind", "mass", "inertia", "force", "torque", "rotor", "delay")
ERROR_EXPERIMENTS = ("wind", "mass", "inertia", "force", "torque")
FRONTIER_EXPERIMENTS = ("wind", "mass", "delay")


@dataclass(frozen=True)
class TargetCheck:
    """One target.

    Attributes
    ----------
    name : str
    met : bool or None
    summary : str
        The measured figures, one sentence.
    details : list of dict
        The points behind it (JSON-ready).
    """

    name: str
    met: bool | None
    summary: str
    details: list[dict[str, Any]] = field(default_factory=list)


def _experiments(points: Points, names: tuple[str, ...]) -> list[Any]:
    """The grid's experiments among ``names`` that have points of their own."""
    have = {k[0] for k in points.stats}
    return [e for e in points.grid.experiments if e.name in names and e.name in have]


def _success(points: Points) -> TargetCheck:
    short, n, seen = [], 0, set()
    for exp in _experiments(points, SUCCESS_EXPERIMENTS):
        for tr in exp.trajectories:
            for x in exp.intensities:
                ours = points.get(exp.name, tr, ROBUST, x)
                name, rate = best_baseline(points, exp.name, tr, x)
                if ours is None or name is None or id(ours) in seen:
                    continue  # (the nominal point stands on every axis: counted once)
                seen.add(id(ours))
                n += 1
                if ours.success_rate < rate:
                    short.append({"experiment": exp.name, "trajectory": tr, "intensity": x,
                                  "ours": ours.success_rate, "best_baseline": name,
                                  "best": rate})
    met = None if n == 0 else not short
    where = "; ".join(f"{d['experiment']} {d['intensity']:g} on {d['trajectory']} "
                      f"({d['ours']:.0%} vs {LABELS[d['best_baseline']]} {d['best']:.0%})"
                      for d in short[:8])
    summ = (f"at {n - len(short)} of {n} points the robust design succeeds at least as often "
            f"as the best baseline" + (f"; short at {len(short)}: {where}" if short else ""))
    return TargetCheck("success", met, summ, short)


def _frontiers(points: Points) -> TargetCheck:
    rows, moved, total = [], 0, 0
    for exp in _experiments(points, FRONTIER_EXPERIMENTS):
        for tr in exp.trajectories:
            ours = frontier(points.axis(exp.name, tr, ROBUST), exp.nominal)
            theirs = {b: frontier(points.axis(exp.name, tr, b), exp.nominal) for b in BASELINES
                      if points.axis(exp.name, tr, b)}
            if not theirs:
                continue
            vals = [v for v in theirs.values() if v is not None]
            best = max(vals) if vals else None
            total += 1
            out = ours is not None and (best is None or ours > best)
            moved += out
            rows.append({"experiment": exp.name, "trajectory": tr, "ours": ours,
                         "best_baseline": best, "axis_end": max(exp.intensities),
                         "baselines": theirs, "moved_out": out})
    met = None if total == 0 else moved == total

    def f(v: float | None) -> str:
        return "none" if v is None else f"{v:g}"

    summ = "; ".join(f"{r['experiment']} on {r['trajectory']}: {f(r['ours'])} vs "
                     f"{f(r['best_baseline'])}" for r in rows)
    return TargetCheck("frontier", met, f"success frontier (robust vs best baseline): {summ}",
                       rows)


def _error(points: Points) -> TargetCheck:
    losses, wins, seen = [], 0, set()
    for exp in _experiments(points, ERROR_EXPERIMENTS):
        for tr in exp.trajectories:
            for x in exp.intensities:
                ours = points.get(exp.name, tr, ROBUST, x)
                if ours is None or id(ours) in seen:
                    continue  # (the nominal point stands on every axis: counted once)
                seen.add(id(ours))
                for b in BASELINES:
                    theirs = points.get(exp.name, tr, b, x)
                    if theirs is None:
                        continue
                    n, a, c = paired_steady(ours, theirs)
                    if n == 0:
                        continue
                    if a < c:
                        wins += 1
                    else:
                        losses.append({"experiment": exp.name, "trajectory": tr,
                                       "intensity": x, "baseline": b, "trials": n,
                                       "ours_m": a, "theirs_m": c})
    total = wins + len(losses)
    where = "; ".join(f"{d['experiment']} {d['intensity']:g} on {d['trajectory']} vs "
                      f"{LABELS[d['baseline']]} ({100 * d['ours_m']:.1f} vs "
                      f"{100 * d['theirs_m']:.1f} cm)" for d in losses[:8])
    summ = (f"lower steady RMSE in {wins} of {total} (point, baseline) pairs where both "
            "succeed" + (f"; not lower in {len(losses)}: {where}" if losses else ""))
    return TargetCheck("error", None if total == 0 else not losses, summ, losses)


def startup(points: Points, own_limit: float) -> dict[str, Any]:
    """The start-up comparison on the circle from rest: each baseline's whole-trial RMSE and
    peak tilt (means over its successful trials) and the robust design's along its tilt
    limits; ``best`` is the baseline with the lowest whole-trial RMSE among those that
    succeed in every trial."""
    base = {}
    for b in BASELINES:
        p = points.get("nominal", "circle", b, 0.0)
        if p is not None:
            base[b] = {"rmse": p.means["rmse"], "peak_tilt_deg": p.means["max_tilt_deg"],
                       "success_rate": p.success_rate}
    full = {b: v for b, v in base.items() if v["success_rate"] == 1.0}
    best = min(full, key=lambda b: full[b]["rmse"]) if full else None
    ours = {x: {"rmse": p.means["rmse"], "rmse_steady": p.means["rmse_steady"],
                "peak_tilt_deg": p.means["max_tilt_deg"], "success_rate": p.success_rate,
                "model_error_max": p.means["model_error_max"]}
            for x, p in points.axis("tilt", "circle", ROBUST)}
    nominal = points.get("nominal", "circle", ROBUST, 0.0)
    if nominal is not None:
        ours.setdefault(own_limit, {"rmse": nominal.means["rmse"],
                                    "rmse_steady": nominal.means["rmse_steady"],
                                    "peak_tilt_deg": nominal.means["max_tilt_deg"],
                                    "success_rate": nominal.success_rate,
                                    "model_error_max": nominal.means["model_error_max"]})
    return {"baselines": base, "best": best, "ours": dict(sorted(ours.items())),
            "own_limit": own_limit}


def _startup(points: Points, own_limit: float) -> TargetCheck:
    s = startup(points, own_limit)
    best = s["best"]
    if best is None:
        return TargetCheck("startup", None, "no baseline succeeded in every circle trial", [s])
    peak = round(float(s["baselines"][best]["peak_tilt_deg"]), 1)
    theirs = s["baselines"][best]["rmse"]
    at = s["ours"].get(peak)
    own = s["ours"].get(own_limit)
    if at is None:
        return TargetCheck("startup", None, f"best baseline {LABELS[best]}: {100 * theirs:.1f} cm "
                           f"at {peak:g} deg peak tilt; the robust design was not flown at that "
                           "limit", [s])
    met = at["success_rate"] == 1.0 and at["rmse"] <= theirs
    own_s = ("" if own is None else f"; at its own {own_limit:g} deg limit "
             f"{100 * own['rmse']:.1f} cm (peak {own['peak_tilt_deg']:.1f} deg)")
    return TargetCheck(
        "startup", met,
        f"whole-trial RMSE on the circle from rest: robust design {100 * at['rmse']:.1f} cm "
        f"with its tilt limit at {peak:g} deg (peak {at['peak_tilt_deg']:.1f} deg) vs "
        f"{LABELS[best]} {100 * theirs:.1f} cm (peak {peak:g} deg){own_s}", [s])


def _delay(points: Points) -> TargetCheck:
    rows: list[dict[str, Any]] = []
    ok, n = True, 0
    exp = next((e for e in points.grid.experiments if e.name == "delay"), None)
    for tr in (exp.trajectories if exp is not None else ()):
        m = {c: margin(points, tr, c) for c in points.controllers()
             if points.axis("delay", tr, c)}
        if ROBUST not in m or "se3" not in m or "indi" not in m:
            continue
        n += 1
        ours, se3, indi = m[ROBUST], m["se3"], m["indi"]
        twice = ours is not None and (se3 is None or ours >= 2 * se3)
        over_indi = ours is not None and (indi is None or ours >= indi)
        ok = ok and twice and over_indi
        rows.append({"trajectory": tr, "margins_ms": m, "twice_se3": twice,
                     "at_least_indi": over_indi, "met": twice and over_indi})

    def f(v: float | None) -> str:
        return "none" if v is None else f"{v:g} ms"

    def yes(v: bool) -> str:
        return "yes" if v else "no"

    summ = "; ".join(f"{r['trajectory']}: robust {f(r['margins_ms'][ROBUST])}, SE3 "
                     f"{f(r['margins_ms']['se3'])}, INDI {f(r['margins_ms']['indi'])} "
                     f"(>= 2x SE3: {yes(r['twice_se3'])}; >= INDI: {yes(r['at_least_indi'])})"
                     for r in rows)
    return TargetCheck("delay", None if n == 0 else ok,
                       f"delay margin (10 ms steps) {summ}", rows)


def speed_limits(points: Points) -> list[dict[str, Any]]:
    """Per shape and controller: the highest speed up to which every trial succeeded and, for
    our designs, the first failed speed's tilt, model error and failure."""
    rows = []
    exp = next((e for e in points.grid.experiments if e.name == "speed"), None)
    for shape in (exp.trajectories if exp is not None else ()):
        for c in points.controllers():
            axis = points.axis("speed", shape, c)
            if not axis:
                continue
            top = frontier(axis, None)
            row: dict[str, Any] = {"shape": shape, "controller": c, "max_speed": top}
            fail: tuple[float, PointStats] | None = next(
                ((x, p) for x, p in axis if p.successes < p.trials), None)
            if fail is not None:
                x, p = fail
                r = next(iter(p.by_seed.values()))
                row.update(first_failure=x, failure=str(r.get("message", "")),
                           tilt_deg=float(r.get("max_tilt_deg", math.nan)),
                           model_error=float(r.get("model_error", math.nan)),
                           model_error_max=float(r.get("model_error_max", math.nan)))
            if top is not None:
                p = dict(axis)[top]
                row.update(tilt_at_max=p.means["max_tilt_deg"],
                           model_error_at_max=p.means["model_error"])
            rows.append(row)
    return rows


def _speed(points: Points) -> TargetCheck:
    rows = speed_limits(points)

    def f(v: float | None) -> str:
        return "none" if v is None else f"{v:g} m/s"

    def shown(c: str) -> bool:
        return c in BASELINES or parse_controller(c)[0] == ROBUST

    summ = "; ".join(f"{r['shape']} {label(r['controller'])} {f(r['max_speed'])}"
                     for r in rows if shown(r["controller"]))
    ours = [r for r in rows if parse_controller(r["controller"])[0] in DESIGNS]
    return TargetCheck("speed", None, f"highest speed completed: {summ}", ours + [
        r for r in rows if r not in ours])


def evaluate(points: Points, *, own_limit: float) -> list[TargetCheck]:
    """Every target: success, frontier, error, start-up, delay margin, speed."""
    return [_success(points), _frontiers(points), _error(points),
            _startup(points, own_limit), _delay(points), _speed(points)]

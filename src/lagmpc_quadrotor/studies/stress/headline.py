"""The README's headline table of the stress study (``headline.md``).

One line per experiment: the success frontier of the robust design and of the best baseline
on hover, circle and random (the largest intensity up to which every trial succeeds; on the
two-sided mass and inertia axes the range), and both steady RMSEs on hover at the largest
intensity where both succeed in every trial; then the delay margins, the start-up on the
circle from rest and the speed sweep.
"""

from __future__ import annotations

import math

from .controllers import BASELINES, LABELS, ROBUST, parse_controller
from .protocol import DEFAULT_TILT_DEG, ERROR_BOUND, STEADY_FROM
from .summary import Points, frontier, margin
from .tables import INFORMATION
from .targets import speed_limits, startup

__all__ = ["headline_markdown"]


def _cm(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{100 * v:.1f}"


def _range(points: Points, exp_name: str, tr: str, c: str) -> tuple[float | None, float | None]:
    exp = points.grid.experiment(exp_name)
    axis = points.axis(exp_name, tr, c)
    hi = frontier(axis, exp.nominal)
    lo = frontier(axis, exp.nominal, upward=False) if exp.nominal != exp.intensities[0] else None
    return lo, hi


def _show(r: tuple[float | None, float | None]) -> str:
    lo, hi = r
    if hi is None:
        return "none"
    return f"{hi:g}" if lo is None else f"{lo:g}–{hi:g}"


def _best(points: Points, exp_name: str, tr: str) -> tuple[tuple[float | None, float | None],
                                                            list[str]]:
    """The widest baseline range on ``tr`` and the baselines that reach it."""
    ranges = {b: _range(points, exp_name, tr, b) for b in BASELINES
              if points.axis(exp_name, tr, b)}

    def width(r: tuple[float | None, float | None]) -> tuple[float, float]:
        lo, hi = r
        return (-math.inf if hi is None else hi, math.inf if lo is None else -lo)

    top = max(ranges.values(), key=width)
    return top, [b for b, r in ranges.items() if r == top]


def _rmse_cell(points: Points, exp_name: str) -> str:
    """Steady RMSE on hover, ours vs the best baseline, at the largest intensity where both
    succeed in every trial."""
    exp = points.grid.experiment(exp_name)
    for x in sorted(exp.intensities, reverse=True):
        ours = points.get(exp_name, "hover", ROBUST, x)
        if ours is None or ours.successes < ours.trials:
            continue
        full = [(p.means["rmse_steady"], b) for b in BASELINES
                if (p := points.get(exp_name, "hover", b, x)) is not None
                and p.successes == p.trials]
        if full:
            err, b = min(full)
            unit = f" {exp.unit}" if exp.unit else ""
            return (f"{_cm(ours.means['rmse_steady'])} vs {_cm(err)} cm ({LABELS[b]}) at "
                    f"{x:g}{unit}")
    return "–"


def headline_markdown(points: Points) -> str:
    """The headline table (module docstring), with the conditions under it."""
    lines = ["| experiment (axis) | robust + preview: every trial succeeds up to (hover · circle "
             "· random) | best baseline | steady RMSE on hover (ours vs best baseline) or "
             "others |", "|---|---|---|---|"]
    have = {k[0] for k in points.stats}
    for exp in points.grid.experiments:
        if exp.name in ("speed", "tilt", "delay") or exp.name not in have:
            continue
        trs = [tr for tr in exp.trajectories if points.axis(exp.name, tr, ROBUST)]
        ours = " · ".join(_show(_range(points, exp.name, tr, ROBUST)) for tr in trs)
        best = [_best(points, exp.name, tr) for tr in trs]
        names = sorted({n for _, ns in best for n in ns}, key=BASELINES.index)
        theirs = " · ".join(_show(r) for r, _ in best)
        unit = f" [{exp.unit}]" if exp.unit else ""
        lo, hi = min(exp.intensities), max(exp.intensities)
        rmse = "–" if exp.name == "delay" else _rmse_cell(points, exp.name)
        lines.append(f"| {exp.name}: {exp.label}{unit}, {lo:g}–{hi:g} | {ours} | {theirs} "
                     f"({'; '.join(LABELS[n] for n in names)}) | {rmse} |")
    if "delay" in have:
        dtrs = points.grid.experiment("delay").trajectories
        m = {c: [margin(points, tr, c) for tr in dtrs] for c in (ROBUST, *BASELINES)
             if points.axis("delay", dtrs[0], c)}

        def ms(v: list[float | None]) -> str:
            return " · ".join("none" if x is None else f"{x:g}" for x in v)

        if ROBUST in m and len(m) > 1:
            base = [b for b in BASELINES if b in m]
            top = max(base, key=lambda b: sum(-1.0 if x is None else x for x in m[b]))
            others = "; ".join(f"{LABELS[b]} {ms(m[b])}" for b in base if b != top)
            lines.append(f"| delay margin [ms]: the largest delay up to which every trial "
                         f"succeeds, 10 ms steps | {ms(m[ROBUST])} | {ms(m[top])} "
                         f"({LABELS[top]}) | {others} |")
    s = startup(points, DEFAULT_TILT_DEG)
    if s["best"] is not None:
        b = s["best"]
        peak = round(float(s["baselines"][b]["peak_tilt_deg"]), 1)
        at, own = s["ours"].get(peak), s["ours"].get(DEFAULT_TILT_DEG)
        start: list[str] = []
        if at is not None:
            start.append(f"{_cm(at['rmse'])} cm with its tilt limit at {peak:g}°")
        if own is not None:
            start.append(f"{_cm(own['rmse'])} cm at {DEFAULT_TILT_DEG:g}°")
        lines.append(f"| start-up: circle from rest (2.5 m/s), whole-trial RMSE | "
                     f"{'; '.join(start)} | {LABELS[b]} {_cm(s['baselines'][b]['rmse'])} cm "
                     f"(peak tilt {peak:g}°) | – |")
    limits = speed_limits(points)
    for shape in ("circle", "lemniscate"):
        rows = {r["controller"]: r for r in limits if r["shape"] == shape}
        mine: list[str] = []
        for c, r in rows.items():
            design, tilt = parse_controller(c)
            if design == ROBUST:
                sp = "none" if r["max_speed"] is None else f"{r['max_speed']:g} m/s"
                mine.append(f"{sp} (tilt limit {DEFAULT_TILT_DEG if tilt is None else tilt:g}°)")
        speeds = [(rows[b]["max_speed"] or 0.0, b) for b in BASELINES if b in rows]
        if mine and speeds:
            fastest = max(v for v, _ in speeds)
            who = "; ".join(LABELS[b] for v, b in speeds if v == fastest)
            lines.append(f"| speed sweep: {shape}, R 3 m, ramped from rest, one lap | "
                         f"{'; '.join(mine)} | {fastest:g} m/s ({who}) | – |")
    note = (f"\nBenchmark vehicle (0.826 kg) in RotorPy, every trial from rest with the rotors "
            f"stopped, {points.grid.trials} seeded trials per point. Success: no flip, no "
            f"RotorPy safety exit, position error ≤ {ERROR_BOUND:g} m for t ≥ {STEADY_FROM:g} s. "
            f"Our design's tilt limit {DEFAULT_TILT_DEG:g}° unless stated. {INFORMATION}\n")
    return "\n".join(lines) + "\n" + note

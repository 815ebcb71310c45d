"""Robust selection of the fast-rate actuator-aware design (``lagmpc robust-tune``).

The fast-rate aware design of :mod:`.robustness` (dt 0.02 s, Np 250, r_u 1, designed for the
vehicle's 60 ms motor lag and one sample of delay) has Laguerre order ``N`` and pole ``a`` per
input. They set how finely the optimiser may shape the first moves, hence how aggressive the
attitude loop is, and they are not fixed by the seed paper. This module selects them by a
stated rule over a grid of candidates:

* **Linear screen** (cheap; its radius is an eligibility filter, its damping ratio is only
  reported): over the uncertainty box
  (mass x0.8 / x1.2, inertia x0.7 / x1.0 / x1.3, plant motor lag 0.75 / 1 / 1.25 x the design
  lag, one sample of plant delay) the worst spectral radius of the unconstrained loop
  (:func:`lagmpc.stability.spectral_radius`) and the least damping ratio of its oscillatory modes
  (:func:`lagmpc.stability.least_damping`).
* **Nonlinear runs** (:data:`RUNS`): every realistic scenario (:data:`.robustness.SCENARIOS`),
  and ``paper-circle`` with the realistic vehicle and sensors and the filter with disturbance
  states (but lag states estimated by the filter, where the realistic scenarios read them from
  the rotors), no wind and **no tilt limit**, whose initial 1.1 m step tilts the
  mismatched vehicle by almost 30 deg. Each is flown once per pair of *selection seeds* for the
  wind gusts and the sensor noise (:data:`SELECTION_SEEDS`, three pairs), none of them the seeds
  in the scenario files, so that the robustness table, flown with the files' own seeds, is a
  held-out check.
* **Rule**: among the candidates that complete every run (every seed pair) and whose
  unconstrained loop is stable over the whole box (worst radius < 1), the one with the
  smallest geometric
  mean over the runs and seed pairs of the steady horizontal RMSE (``max(rmse_x, rmse_y)``);
  the geometric
  mean weighs a hover (centimetres) and a figure-eight near its tilt budget (decimetres)
  alike. Ties go to the smaller ``N``.

The linear screen alone does not select: on this vehicle the candidate with the best
worst-case damping ratio is not the one that completes the most runs (the tilt limits bind
under gusts, and the unconstrained loop says nothing about them).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from lagmpc.stability import least_damping, spectral_radius

from ..scenarios import ConfigError, load_scenario, run
from .base import Progress, Published, Results, Study
from .lag_margins import plant_loop_matrix
from .robustness import SCENARIOS

__all__ = ["BOX", "CANDIDATES", "RUNS", "SELECTION_SEEDS", "STUDY", "Candidate", "TuningRow",
           "linear_screen", "robust_tuning", "select", "tuning_json", "tuning_markdown"]

BASE = ["controller.dt=0.02", "controller.Np=250", "controller.r_u=1.0", "controller.alpha=1.0",
        "controller.constraint_instants=25", "controller.actuator_aware=true",
        "controller.delay_steps=1", "controller.solver='active-set'"]
"""Settings shared by every candidate (the fast-rate aware design without ``N`` and ``a``)."""

CANDIDATES: tuple[tuple[int, float], ...] = tuple(
    itertools.product((4, 5, 6, 7, 8, 10), (0.85, 0.9, 0.95)))
"""Grid of ``(N, a)``."""

BOX = {"mass_scale": (0.8, 1.2), "inertia_scale": (0.7, 1.0, 1.3),
       "lag_factor": (0.75, 1.0, 1.25), "plant_delay": (1,)}
"""Uncertainty box of the linear screen (the design lag is the scenario's motor lag)."""

_MISMATCHED = ["vehicle.motor_time_constant=0.06", "simulation.delay_steps=1",
               "mismatch.mass_scale=1.2", "mismatch.inertia_scale=1.3",
               "estimator.kind='kalman'", "estimator.input_disturbances=true",
               "sensors.position_sigma=0.01", "sensors.attitude_sigma_deg=0.5",
               "sensors.rate_sigma_dps=1.0", "duration=40.0", "metrics.transient=20.0"]
RUNS: dict[str, tuple[str, list[str]]] = {
    **{sc: (sc, []) for sc in SCENARIOS},
    "mismatched-circle": ("paper-circle", _MISMATCHED),
}
"""Selection runs: name -> (scenario, settings over it)."""

SELECTION_SEEDS: tuple[tuple[int, int], ...] = ((101, 102), (103, 104), (105, 106))
"""``(wind.seed, sensors.seed)`` pairs: every selection run is flown once per pair."""


@dataclass(frozen=True)
class Candidate:
    """One ``(N, a)`` of the grid."""

    N: int
    a: float

    def __post_init__(self) -> None:
        if isinstance(self.N, bool) or not isinstance(self.N, int) or not 1 <= self.N <= 100:
            raise ValueError(f"Parameter N must be an integer in [1, 100], got {self.N!r}")
        if not (isinstance(self.a, int | float) and math.isfinite(self.a) and 0 <= self.a < 1):
            raise ValueError(f"Parameter a must be a number in [0, 1), got {self.a!r}")

    @property
    def settings(self) -> list[str]:
        """Scenario settings of the candidate design."""
        return [*BASE, f"controller.N={self.N}", f"controller.a={self.a}"]


@dataclass(frozen=True)
class TuningRow:
    """Linear screen and nonlinear runs of one candidate.

    ``rmse`` maps a run to its steady horizontal RMSE (m; the geometric mean over the seed
    pairs), ``None`` when the run did not complete for some seed pair; ``messages`` holds the
    exit message of those runs; ``per_seed`` the RMSE of each seed pair (``None``: did not
    complete).
    """

    candidate: Candidate
    worst_radius: float
    worst_damping: float
    rmse: dict[str, float | None]
    messages: dict[str, str]
    per_seed: dict[str, tuple[float | None, ...]] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """Every run completed."""
        return all(v is not None for v in self.rmse.values())

    @property
    def eligible(self) -> bool:
        """Every run completed and the loop is stable over the whole box."""
        return self.completed and self.worst_radius < 1.0

    @property
    def score(self) -> float:
        """Geometric mean of the horizontal RMSE over the runs, m (``inf`` if one failed)."""
        vals = [v for v in self.rmse.values() if v is not None]
        if not vals or len(vals) < len(self.rmse):
            return math.inf
        return _geomean(vals)


def _check_box(box: dict[str, tuple[float, ...]]) -> None:
    keys = set(BOX)
    if set(box) != keys:
        raise ValueError(f"Parameter box must have exactly the keys {sorted(keys)}, got "
                         f"{sorted(box)}")
    for k, vals in box.items():
        vals = tuple(vals)
        if not vals:
            raise ValueError(f"Parameter box[{k!r}] must hold at least one value")
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                    or v < 0 or (k != "plant_delay" and v <= 0):
                raise ValueError(f"Parameter box[{k!r}] must hold positive finite numbers "
                                 f"(plant_delay: integers >= 0), got {v!r}")
            if k == "plant_delay" and float(v) != int(v):
                raise ValueError(f"Parameter box['plant_delay'] must hold integers, got {v!r}")


def linear_screen(settings: Sequence[str], *, scenario: str = "realistic-circle",
                  box: dict[str, tuple[float, ...]] | None = None) -> tuple[float, float]:
    """Worst spectral radius and least damping ratio of a design over the uncertainty box.

    The design is the scenario's with ``settings`` and keeps its own design lag
    (:func:`~lagmpc_quadrotor.studies.lag_margins.plant_loop_matrix`); the plant's motor lag is the
    scenario vehicle's ``motor_time_constant`` (s) times each ``lag_factor``, with each
    ``mass_scale``, ``inertia_scale`` and ``plant_delay`` (samples) of the box.

    Returns
    -------
    (float, float)
        Worst spectral radius (per sample; < 1 is stable) and least damping ratio of the
        oscillatory modes (:func:`lagmpc.stability.least_damping`) over the box.

    Raises
    ------
    ValueError
        On a malformed box, or when no point of the box can be evaluated (the design has
        more delay states than every plant delay of the box).
    """
    box = BOX if box is None else box
    _check_box(box)
    cfg0 = load_scenario(scenario, settings=list(settings))
    tau0 = float(cfg0["vehicle"]["motor_time_constant"])
    dt = float(cfg0["controller"]["dt"])
    worst_r, worst_z, n = 0.0, math.inf, 0
    for ms, isc, f, d in itertools.product(box["mass_scale"], box["inertia_scale"],
                                           box["lag_factor"], box["plant_delay"]):
        cfg = {**cfg0, "mismatch": {"mass_scale": float(ms), "inertia_scale": float(isc)}}
        M = plant_loop_matrix(cfg, tau0 * float(f), int(d))
        if M is None:
            continue
        n += 1
        worst_r = max(worst_r, spectral_radius(M))
        worst_z = min(worst_z, least_damping(M, dt))
    if n == 0:
        raise ValueError("No point of the box could be evaluated: the design has more delay "
                         "states than every plant_delay of the box")
    return worst_r, worst_z


def _geomean(vals: Sequence[float]) -> float:
    """Geometric mean of positive values (floored at 1e-12 m)."""
    return math.exp(sum(math.log(max(v, 1e-12)) for v in vals) / len(vals))


def _horizontal_rmse(r: Any) -> float | None:
    if not r.result.success or r.metrics.rmse_steady is None:
        return None
    return float(max(r.metrics.rmse_steady[0], r.metrics.rmse_steady[1]))


def robust_tuning(*, candidates: Sequence[tuple[int, float]] = CANDIDATES,
                  runs: Sequence[str] = tuple(RUNS),
                  seeds: Sequence[tuple[int, int]] = SELECTION_SEEDS,
                  settings: Sequence[str] = (),
                  progress: Callable[[str], None] | None = None) -> list[TuningRow]:
    """Linear screen and selection runs of every candidate.

    Parameters
    ----------
    candidates : sequence of (int, float)
        ``(N, a)`` pairs.
    runs : sequence of str
        Names of :data:`RUNS` flown per candidate.
    seeds : sequence of (int, int)
        ``(wind.seed, sensors.seed)`` pairs; every run is flown once per pair.
    settings : sequence of str
        Extra settings for every run and for the linear screen (e.g. ``duration=10.0`` with
        ``metrics.transient=5.0`` for a short check: every run needs a steady window).

    Returns
    -------
    list of TuningRow
        One row per candidate, in the order given.

    Raises
    ------
    ValueError
        On an empty candidate, run or seed list, an unknown run name, a malformed candidate, or a
        run whose duration does not exceed its ``metrics.transient`` (no steady RMSE).
    ConfigError
        On an invalid setting.
    """
    if not candidates:
        raise ValueError("Parameter candidates must name at least one (N, a) pair")
    if not runs:
        raise ValueError("Parameter runs must name at least one run")
    unknown = [r for r in runs if r not in RUNS]
    if unknown:
        raise ValueError(f"Parameter runs has unknown names {unknown}: expected some of "
                         f"{list(RUNS)}")
    if not seeds or any(len(p) != 2 for p in seeds):
        raise ValueError(f"Parameter seeds must be a non-empty sequence of (wind, sensors) "
                         f"seed pairs, got {seeds!r}")
    seed_sets = [[f"wind.seed={operator.index(w)}", f"sensors.seed={operator.index(n)}"]
                 for w, n in seeds]
    cands = []
    for N, a in candidates:
        try:
            n_int = operator.index(N)
        except TypeError:
            raise ValueError(f"Parameter candidates: N must be an integer, got {N!r}") from None
        cand = Candidate(n_int, float(a))
        for name in runs:  # every configuration checked before anything is flown
            sc, sets = RUNS[name]
            cfg = load_scenario(sc, settings=[*cand.settings, *sets, *seed_sets[0],
                                              *settings])
            if cfg["duration"] <= cfg["metrics"]["transient"]:
                raise ValueError(
                    f"Run {name!r}: duration {cfg['duration']:g} s must exceed "
                    f"metrics.transient {cfg['metrics']['transient']:g} s (no steady window)")
        cands.append(cand)
    rows = []
    for cand in cands:
        if progress is not None:
            progress(f"robust-tune: N={cand.N}, a={cand.a:g}")
        wr, wz = linear_screen([*cand.settings, *settings])
        rmse: dict[str, float | None] = {}
        msgs: dict[str, str] = {}
        per: dict[str, tuple[float | None, ...]] = {}
        for name in runs:
            sc, sets = RUNS[name]
            vals: list[float | None] = []
            for ss in seed_sets:
                r = run(load_scenario(sc, settings=[*cand.settings, *sets, *ss, *settings]))
                vals.append(_horizontal_rmse(r))
                if vals[-1] is None and name not in msgs:
                    msgs[name] = r.result.message
            per[name] = tuple(vals)
            ok = [v for v in vals if v is not None]
            rmse[name] = _geomean(ok) if len(ok) == len(vals) else None
            if rmse[name] is None:
                msgs[name] = f"{len(vals) - len(ok)} of {len(vals)} seed pairs: {msgs[name]}"
        rows.append(TuningRow(cand, wr, wz, rmse, msgs, per))
    return rows


def select(rows: Sequence[TuningRow]) -> TuningRow | None:
    """The selected row (module docstring's rule); ``None`` if no candidate is eligible."""
    ok = [r for r in rows if r.eligible]
    if not ok:
        return None
    return min(ok, key=lambda r: (r.score, r.candidate.N, r.candidate.a))


def _cell(v: float | None, message: str) -> str:
    if v is not None:
        return f"{100 * v:.1f}"
    return "flip" if "flip" in message else "fail"


def tuning_markdown(rows: Sequence[TuningRow]) -> str:
    """The table printed by ``lagmpc robust-tune``, the selected row in bold."""
    if not rows:
        return "No candidates.\n"
    scs = list(rows[0].rmse)
    best = select(rows)
    lines = ["| N | a | worst radius | least damping | " + " | ".join(
        f"{s} [cm]" for s in scs) + " | geo. mean [cm] |",
        "|---|---|---|---|" + "---|" * len(scs) + "---|"]
    for r in rows:
        cells = [_cell(r.rmse[s], r.messages.get(s, "")) for s in scs]
        score = "–" if math.isinf(r.score) else f"{100 * r.score:.1f}"
        line = (f"| {r.candidate.N} | {r.candidate.a:g} | {r.worst_radius:.4f} | "
                f"{r.worst_damping:.3f} | " + " | ".join(cells) + f" | {score} |")
        if r is best:
            line = "| " + " | ".join(f"**{c.strip()}**" for c in line.strip("|").split("|")) + " |"
        lines.append(line)
    sel = ("no candidate is eligible" if best is None else
           f"selected: N = {best.candidate.N}, a = {best.candidate.a:g}")
    return "\n".join(lines) + "\n\nSteady horizontal RMSE `max(x, y)` per run, geometric " \
        "mean over the selection seed pairs (a failed cell: some seed pair did not complete); " \
        f"eligible: every run completes and worst radius < 1; {sel}.\n"


def _candidates(args: argparse.Namespace) -> tuple[tuple[int, float], ...]:
    if not (args.N or args.a):
        return CANDIDATES
    Ns = sorted(set(args.N or (n for n, _ in CANDIDATES)))
    As = sorted(set(args.a or (a for _, a in CANDIDATES)))
    return tuple((n, a) for n in Ns for a in As)


def _check(args: argparse.Namespace) -> None:
    for n in args.N or ():
        if not 1 <= n <= 100:
            raise ConfigError(f"--N {n}: expected an integer from 1 to 100")
    for a in args.a or ():
        if not (math.isfinite(a) and 0 <= a < 1):
            raise ConfigError(f"--a {a:g}: expected a number with 0 <= a < 1")


def tuning_json(rows: Sequence[TuningRow]) -> dict[str, Any]:
    """JSON of the table: every row, the selection and the seed pairs."""
    best = select(rows)
    return {
        "rows": [{"N": r.candidate.N, "a": r.candidate.a, "worst_radius": r.worst_radius,
                  "worst_damping": r.worst_damping, "rmse": r.rmse, "messages": r.messages,
                  "rmse_per_seed_pair": {k: list(v) for k, v in r.per_seed.items()},
                  "score": None if r.score == float("inf") else r.score} for r in rows],
        "selected": None if best is None else {"N": best.candidate.N, "a": best.candidate.a},
        "seed_pairs": [list(p) for p in SELECTION_SEEDS],
    }


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    try:
        rows = robust_tuning(candidates=_candidates(args),
                             runs=tuple(dict.fromkeys(args.run or RUNS)),
                             settings=tuple(args.set), progress=progress.message)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    text = tuning_markdown(rows)
    return Results(text=text, files={"robust_tuning.md": text,
                                     "robust_tuning.json": json.dumps(tuning_json(rows),
                                                                      indent=1)},
                   failed=() if select(rows) is not None else ("no candidate is eligible",))


def _arguments(rt: argparse.ArgumentParser) -> None:
    rt.add_argument("--run", action="append", choices=list(RUNS), metavar="NAME",
                    help="only this selection run (repeatable): " + ", ".join(RUNS))
    rt.add_argument("--N", type=int, action="append", metavar="N",
                    help="candidate Laguerre order (repeatable; default: the module's grid)")
    rt.add_argument("--a", type=float, action="append", metavar="A",
                    help="candidate Laguerre pole (repeatable)")


STUDY = Study(
    name="robust-tune",
    help="select the fast-rate aware design's N and a over the realistic scenarios",
    description="Fly every (N, a) candidate of the fast-rate actuator-aware design on the "
                "realistic scenarios with selection seeds, screen its unconstrained loop over "
                "the mass/inertia/lag box, and select by the rule of "
                "lagmpc_quadrotor.studies.robust_tuning; writes robust_tuning.md/json.",
    add_arguments=_arguments, run=_run, check=_check, figures=False, slow=True,
    published=(Published(args=("--set", "controller.backend='reference'")),))
"""The study: ``lagmpc robust-tune`` (the compiled step by default where numba is installed;
the published selection flies the reference step, so that it does not depend on numba: near
their limit some candidates' runs differ visibly between the two)."""

"""RotorPy's own ``SE3Control`` beside our designs, all flown in RotorPy (needs ``[rotorpy]``).

Designs, on the paper's vehicle (Table 1) in RotorPy under the same conditions:

* ``paper`` -- the scenario's Laguerre MPC (Table 2, set-point mode), 10 Hz, through
  :class:`~lagmpc_quadrotor.rotorpy.RotorPyPlant`;
* ``preview`` -- the same with reference preview;
* ``se3`` -- RotorPy's geometric controller (Lee et al.) with its default gains and the
  trajectory's velocity/acceleration feedforward, run at RotorPy's ``sim_rate`` (100 Hz) in its
  ``rotorpy.environments.Environment``;
* the actuator-aware designs of ``lagmpc robustness``
  (:data:`lagmpc_quadrotor.studies.robustness.DESIGNS`, all but ``paper``), designed for the
  condition's motor lag, with ``controller.delay_steps = 0`` since these conditions have no
  computation delay: ``aware (dt 0.1)`` (the paper's rate and horizon), ``fast-rate aware
  (dt 0.02)`` (Np 250), the robust fast-rate design and its preview variant (reference
  preview: our counterpart of SE3's feedforward). Settings in :data:`DESIGN_SETTINGS`.

``--realistic``: the realistic scenarios of ``lagmpc robustness`` flown on our nonlinear plant
and in RotorPy side by side (:mod:`.rotorpy_realistic`).

Conditions (:data:`CONDITIONS`): motor lag 5, 30, 50 ms in still air; RotorPy's Hummingbird
aerodynamics (frame and rotor drag) with a constant 2 m/s wind along north at 5 ms lag; and
both (30 ms lag with drag and wind).

Measures, from the states in our NED frame: ``completed`` (the run reached its end with no
flip past 90 degrees and no RotorPy failure exit), ``steady error`` (RMS of the 3-D position
error over ``t >= metrics.transient`` of the scenario, m), ``max tilt`` (largest angle between
the body z axis and the vertical, ``acos(cos phi cos theta)``, degrees).
"""

from __future__ import annotations

import argparse
import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..scenarios import ConfigError, load_scenario, run
from ..trajectories import make_trajectory
from .base import Progress, Published, Results, Study
from .designs import reference_step

__all__ = ["CONDITIONS", "DESIGNS", "DESIGN_SETTINGS", "STUDY",
           "TRAJECTORIES", "BaselineRow", "baseline_markdown",
           "baseline_rows_from_json", "baseline_rows_json", "fly_se3", "run_baseline",
           "se3_headline"]

TRAJECTORIES = ("paper-circle", "paper-helix", "fast-circle")


def _no_delay(settings: Sequence[str]) -> list[str]:
    return [("controller.delay_steps=0" if x.startswith("controller.delay_steps=") else x)
            for x in settings]


def _aware_designs() -> dict[str, list[str]]:
    """The actuator-aware designs of ``lagmpc robustness`` (all but its ``paper``), without
    their one-sample delay model; names without the ``d 1`` tag."""
    from .robustness import DESIGNS as ROBUST

    return {re.sub(r",? ?d 1\)", ")", k).replace(" ()", ""): _no_delay(v)
            for k, v in ROBUST.items() if k != "paper"}


DESIGN_SETTINGS: dict[str, list[str]] = {
    "paper": [], "preview": ["controller.preview=true"], **_aware_designs(), "se3": []}
"""Settings of each design over the trajectory's scenario (``se3`` is RotorPy's controller)."""
DESIGNS = tuple(DESIGN_SETTINGS)
HUMMINGBIRD_AERO: dict[str, Any] = {"c_D": (0.5e-2, 0.5e-2, 1e-2), "k_d": 1.19e-4, "k_z": 2.32e-4}
"""RotorPy's ``hummingbird_params`` drag terms (translational lift and flapping left at 0)."""
CONDITIONS: dict[str, dict[str, Any]] = {
    "lag 5 ms": {"tau_m": 0.005, "aero": False, "wind": (0.0, 0.0, 0.0)},
    "lag 30 ms": {"tau_m": 0.030, "aero": False, "wind": (0.0, 0.0, 0.0)},
    "lag 50 ms": {"tau_m": 0.050, "aero": False, "wind": (0.0, 0.0, 0.0)},
    "drag+wind": {"tau_m": 0.005, "aero": True, "wind": (2.0, 0.0, 0.0)},
    "lag 30 ms+drag+wind": {"tau_m": 0.030, "aero": True, "wind": (2.0, 0.0, 0.0)},
}
"""Condition name -> motor time constant (s), RotorPy aerodynamics on/off, wind (m/s, NED)."""


@dataclass(frozen=True)
class BaselineRow:
    """One trajectory x condition x design.

    Attributes
    ----------
    trajectory, condition, design : str
    completed : bool
    steady_error : float
        RMS 3-D position error over the steady window, m (``nan`` if the run ended earlier).
    max_tilt_deg : float
        Largest true tilt, degrees.
    message : str
    """

    trajectory: str
    condition: str
    design: str
    completed: bool
    steady_error: float
    max_tilt_deg: float
    message: str


def _measures(t: np.ndarray, X: np.ndarray, ref: np.ndarray, transient: float
              ) -> tuple[float, float]:
    e = ref[:, :3] - X[:, :3]
    steady = t >= transient
    err = float(np.sqrt(np.mean(np.sum(e[steady] ** 2, axis=1)))) if steady.any() else math.nan
    return err, _true_tilt(X)


SOLVER_SETTINGS = ("rotorpy.rtol=1e-6", "rotorpy.atol=1e-8")
"""RotorPy integrator tolerances of the table (every design; RotorPy's defaults are 1e-3/1e-6,
the agreement tests use 1e-8/1e-10). The table's differences are orders above this error."""


def _settings(condition: dict[str, Any]) -> list[str]:
    s = [*SOLVER_SETTINGS, f"vehicle.motor_time_constant={condition['tau_m']}",
         "plant=rotorpy"]
    if condition["aero"]:
        a = HUMMINGBIRD_AERO
        s += ["rotorpy.aero=true", f"rotorpy.drag={list(a['c_D'])}",
              f"rotorpy.rotor_drag={[a['k_d'], a['k_z']]}", "wind.drag_coefficient=0.0",
              f"wind.velocity={list(condition['wind'])}"]
    return s


class _StepStartWind:
    """A RotorPy wind profile read at the *start* of each RotorPy step.

    RotorPy's ``Environment.run`` advances its clock before it asks for the wind, so the step
    from ``t`` to ``t + h`` would see the wind at ``t + h``: one step early at every change of
    sample. This wrapper asks the profile for ``t - h`` instead, so each step is driven by the
    wind at its start, as in :class:`~lagmpc_quadrotor.rotorpy.RotorPyPlant` and in our
    plant.
    """

    def __init__(self, profile: Any, h: float) -> None:
        self.profile = profile
        self.h = float(h)

    def update(self, t: float, position: Any = None) -> Any:
        return self.profile.update(max(0.0, float(t) - self.h), position)


def fly_se3(cfg: dict[str, Any], *, sim_rate: float = 100.0) -> tuple[np.ndarray, np.ndarray,
                                                                        str, bool]:
    """Fly RotorPy's ``SE3Control`` on a validated ``plant = "rotorpy"`` configuration.

    The vehicle, drag and wind are those of
    :func:`~lagmpc_quadrotor.scenarios.plants.rotorpy_plant` (``wind.*`` with
    ``wind.drag_coefficient`` or ``rotorpy.aero``; the mismatched vehicle of ``mismatch.*``);
    SE3Control gets the nominal vehicle's parameters and the true state (no sensors).

    Returns
    -------
    t : ndarray, shape (K,)
        s.
    X : ndarray, shape (K, 12)
        Our states (NED/FRD).
    message : str
        RotorPy's exit status text.
    ok : bool
        RotorPy's exit was not a failure.
    """
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    from ..rotorpy import (
        RotorPyTrajectory,
        quad_params_from,
        state_from_rotorpy,
        state_to_rotorpy,
    )
    from ..scenarios.plants import plant_params, rotorpy_aero_and_wind
    from ..vehicle.params import QuadrotorParams

    params = plant_params(cfg)
    rp = cfg["rotorpy"]
    aero, wind = rotorpy_aero_and_wind(cfg, params)
    qp = quad_params_from(params, aero)
    veh = Multirotor(qp, initial_state=state_to_rotorpy(np.zeros(12), params),
                     control_abstraction="cmd_ctbm", aero=aero is not None,
                     integrator_kwargs={"method": "RK45", "rtol": rp["rtol"],
                                        "atol": rp["atol"]})
    # SE3Control is designed on the nominal vehicle (a mass/inertia mismatch is the plant's)
    nominal = quad_params_from(QuadrotorParams(**cfg["vehicle"]), aero)
    env = Environment(vehicle=veh, controller=SE3Control(nominal),
                      trajectory=RotorPyTrajectory(make_trajectory(cfg["trajectory"])),
                      wind_profile=(_StepStartWind(wind, 1.0 / sim_rate)
                                    if aero is not None and wind is not None else None),
                      sim_rate=sim_rate, world=World.empty((-50, 50, -50, 50, -50, 50)))
    res = env.run(t_final=float(cfg["duration"]), terminate=False)
    st = res["state"]
    X = np.array([state_from_rotorpy({k: st[k][i] for k in ("x", "v", "q", "w")})
                  for i in range(len(res["time"]))])
    status = res["exit"]
    ok = status is None or status.name in ("TIMEOUT", "COMPLETE")
    return np.asarray(res["time"]), X, "" if status is None else status.value, ok


def run_baseline(*, trajectories: Sequence[str] = TRAJECTORIES,
                 conditions: Sequence[str] = tuple(CONDITIONS),
                 designs: Sequence[str] = DESIGNS, duration: float | None = 40.0,
                 settings: Sequence[str] = (),
                 progress: Callable[[str], None] | None = None) -> list[BaselineRow]:
    """Fly every trajectory x condition x design in RotorPy.

    Parameters
    ----------
    trajectories : sequence of str
        Scenario names.
    conditions : sequence of str
        Keys of :data:`CONDITIONS`.
    designs : sequence of str
        Subset of :data:`DESIGNS`.
    duration : float or None
        Flight time, s (None: the scenario's own).
    settings : sequence of str
        Extra ``KEY=VALUE`` overrides for every run.
    """
    for c in conditions:
        if c not in CONDITIONS:
            raise ValueError(f"Parameter conditions has {c!r}; valid: {', '.join(CONDITIONS)}")
    for d in designs:
        if d not in DESIGNS:
            raise ValueError(f"Parameter designs has {d!r}; valid: {', '.join(DESIGNS)}")
    rows = []
    for name in trajectories:
        for cname in conditions:
            base = _settings(CONDITIONS[cname]) + list(settings)
            if duration is not None:
                base.append(f"duration={float(duration)}")
            for d in designs:
                if progress is not None:
                    progress(f"{name} / {cname} / {d}")
                cfg = reference_step(load_scenario(name, settings=base + DESIGN_SETTINGS[d]), base)
                transient = float(cfg["metrics"]["transient"])
                if d == "se3":
                    t, X, msg, ok = fly_se3(cfg)
                    traj = make_trajectory(cfg["trajectory"])
                    done = ok and bool(np.isfinite(X).all()) and t[-1] >= cfg["duration"] - 1e-6
                    err, tilt = _measures(t, X, traj.outputs(t), transient)
                    done = done and tilt < 90.0
                    msg = msg or "completed"
                else:
                    r = run(cfg)
                    res = r.result
                    done = res.success
                    err, tilt = _measures(res.t, res.states, res.reference, transient)
                    msg = res.message
                rows.append(BaselineRow(name, cname, d, bool(done),
                                        err if done else math.nan, tilt, msg))
    return rows


def baseline_markdown(rows: Sequence[BaselineRow]) -> str:
    """The table: one line per trajectory x condition, per design ``completed / steady error
    (m) / max true tilt (deg)``."""
    designs = list(dict.fromkeys(r.design for r in rows))
    head = "| trajectory | condition | " + " | ".join(designs) + " |"
    sep = "|---|---|" + "---|" * len(designs)
    lines = [
        "Each cell: completed? / steady RMS 3-D position error (m) / max true tilt (deg); "
        "all flown in RotorPy.", "", head, sep]
    keys = list(dict.fromkeys((r.trajectory, r.condition) for r in rows))
    by = {(r.trajectory, r.condition, r.design): r for r in rows}
    for tr, c in keys:
        cells = []
        for d in designs:
            r = by.get((tr, c, d))
            if r is None:
                cells.append("-")
            elif r.completed:
                cells.append(f"yes / {r.steady_error:.3g} / {r.max_tilt_deg:.1f}")
            else:
                cells.append(f"**no** / - / {r.max_tilt_deg:.0f}")
        lines.append(f"| {tr} | {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def se3_headline(rows: Sequence[BaselineRow], *, ours: str = "fast-rate robust + preview",
                 paper: str = "paper",
                 trajectories: Sequence[str] = ("paper-circle", "fast-circle")) -> str:
    """The README's table: per trajectory x condition, RotorPy's SE3Control, the paper's
    design and ``ours`` (completed? / steady RMS 3-D error / max true tilt)."""
    by = {(r.trajectory, r.condition, r.design): r for r in rows}
    rows = [r for r in rows if r.trajectory in trajectories]

    def cell(r: BaselineRow | None) -> str:
        if r is None:
            return "-"
        if not r.completed:
            return f"**flips** ({r.max_tilt_deg:.0f}°)"
        err = r.steady_error
        e = f"{100 * err:.2g} cm" if err >= 1e-3 else f"{err:.1e} m"
        return f"{e}, {r.max_tilt_deg:.0f}°"

    lines = [f"| trajectory | condition | SE3Control | {paper} (Table 2) | {ours} |",
             "|---|---|---|---|---|"]
    for tr, c in dict.fromkeys((r.trajectory, r.condition) for r in rows):
        lines.append(f"| {tr} | {c} | {cell(by.get((tr, c, 'se3')))} "
                     f"| {cell(by.get((tr, c, paper)))} | {cell(by.get((tr, c, ours)))} |")
    return "\n".join(lines) + "\n"


def _true_tilt(X: np.ndarray) -> float:
    c = np.clip(np.cos(X[:, 6]) * np.cos(X[:, 7]), -1.0, 1.0)
    return float(np.rad2deg(np.arccos(c)).max())


def baseline_rows_json(rows: Sequence[BaselineRow]) -> list[dict[str, Any]]:
    """JSON-ready rows of :func:`run_baseline` (``steady_error`` ``None`` when not finite)."""
    out = []
    for r in rows:
        d = dict(r.__dict__)
        d["steady_error"] = r.steady_error if math.isfinite(r.steady_error) else None
        out.append(d)
    return out


def baseline_rows_from_json(data: Sequence[dict[str, Any]]) -> list[BaselineRow]:
    """Inverse of :func:`baseline_rows_json`."""
    return [BaselineRow(**{**d, "steady_error": math.nan if d["steady_error"] is None
                           else float(d["steady_error"])}) for d in data]


def _check(args: argparse.Namespace) -> None:
    try:
        import rotorpy  # noqa: F401
    except ImportError as exc:
        raise ConfigError("rotorpy-baseline needs RotorPy: pip install 'lagmpc[rotorpy]'") from exc
    if args.agreement and args.realistic:
        raise ConfigError("--agreement and --realistic are separate tables: give one")
    if args.scenario and not args.realistic:
        raise ConfigError("--scenario selects realistic scenarios: use it with --realistic "
                          "(the SE3 table takes --trajectory)")


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    try:
        if args.agreement:  # printed only
            from .rotorpy_agreement import agreement_markdown

            text = agreement_markdown(duration=30.0 if args.duration is None else args.duration,
                                      settings=tuple(args.set))
            return Results(text=text)
        if args.realistic:
            from .rotorpy_realistic import realistic_markdown, run_realistic

            rrows = run_realistic(scenarios=tuple(args.scenario) or None,
                                  duration=args.duration, settings=tuple(args.set),
                                  progress=progress.message)
            text = realistic_markdown(rrows)
            return Results(text=text.rstrip("\n"), files={
                "realistic.md": text,
                "realistic.json": json.dumps([r.__dict__ for r in rrows], indent=1) + "\n"})
        trajs = tuple(args.trajectory) or (TRAJECTORIES[:1] if args.quick else TRAJECTORIES)
        conds = tuple(args.condition) or (("lag 5 ms", "lag 30 ms") if args.quick else ())
        kw = {"conditions": conds} if conds else {}
        rows = run_baseline(trajectories=trajs,
                            duration=40.0 if args.duration is None else args.duration,
                            settings=tuple(args.set), progress=progress.message, **kw)
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    md = baseline_markdown(rows)
    return Results(text=md, files={
        "rotorpy_baseline.md": md + "\n", "headline.md": se3_headline(rows),
        "rotorpy_baseline.json": json.dumps(baseline_rows_json(rows), indent=1) + "\n"})


def _arguments(rb: argparse.ArgumentParser) -> None:
    rb.add_argument("--out", default="results", metavar="DIR",
                    help="output directory (default: results)")
    rb.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a configuration key in every run (repeatable)")
    rb.add_argument("--duration", type=float, default=None,
                    help="flight time, s (default 40; with --realistic each scenario's own)")
    rb.add_argument("--trajectory", action="append", default=[], metavar="SCENARIO",
                    help="scenario to fly (repeatable; default paper-circle, paper-helix, "
                         "fast-circle)")
    rb.add_argument("--condition", action="append", default=[], metavar="NAME",
                    help="condition (repeatable): 'lag 5 ms', 'lag 30 ms', 'lag 50 ms', "
                         "'drag+wind', 'lag 30 ms+drag+wind' (default: all)")
    rb.add_argument("--quick", action="store_true",
                    help="paper-circle under lag 5 and 30 ms only")
    rb.add_argument("--agreement", action="store_true",
                    help="instead: our nonlinear plant vs RotorPy on the same runs (5 ms lag)")
    rb.add_argument("--realistic", action="store_true",
                    help="instead: the realistic scenarios x the designs of 'lagmpc "
                         "robustness' on our nonlinear plant and in RotorPy side by side "
                         "(one wind key, RotorPy's drag model); writes realistic.md/json")
    rb.add_argument("--scenario", action="append", default=[], metavar="NAME",
                    help="with --realistic: only this realistic scenario (repeatable)")
    rb.add_argument("-q", "--quiet", action="store_true", help="no progress messages")


STUDY = Study(
    name="rotorpy-baseline", help="RotorPy's SE3Control beside our designs, flown in RotorPy",
    description="Fly the paper design, the preview design, the actuator-aware designs and "
                "RotorPy's SE3Control in RotorPy under motor lag 5/30/50 ms, drag + constant "
                "wind, and both; print and write rotorpy_baseline.md (completed?, steady "
                "error, max true tilt). Needs lagmpc[rotorpy].",
    add_arguments=_arguments, run=_run, check=_check, figures=False, slow=True,
    writes=lambda args: not args.agreement, common_options=False,
    published=(Published(("--agreement", "--duration", "30"), stdout="agreement.md"),
               Published(), Published(("--realistic",)),
               Published(("--realistic", "--set", "rotorpy.linear_drag_axes='xy'"),
                         out="linear-drag-xy")))
"""The study: ``lagmpc rotorpy-baseline``."""

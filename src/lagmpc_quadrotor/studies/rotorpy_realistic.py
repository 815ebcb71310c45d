"""The realistic scenarios flown on our nonlinear plant and in RotorPy side by side
(``lagmpc rotorpy-baseline --realistic``; needs ``[rotorpy]``).

The realistic scenarios of ``lagmpc robustness`` (its designs, lag, delay, mismatch, wind +
gusts, drag, noise, Kalman filter) on both plants: :func:`run_realistic` flies them,
:func:`realistic_markdown` puts each pair on one line.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..scenarios import load_scenario, run
from .designs import reference_step
from .rotorpy_baseline import SOLVER_SETTINGS

__all__ = ["RealisticRow", "realistic_markdown", "run_realistic"]


@dataclass(frozen=True)
class RealisticRow:
    """One realistic scenario x design on one plant.

    Attributes
    ----------
    scenario, design : str
    plant : {"nonlinear", "rotorpy"}
    completed : bool
    message : str
        The run's exit message.
    rmse_steady : tuple of 3 float or None
        RMSE after ``metrics.transient`` per axis x, y, z, m (``None`` unless completed).
    max_true_tilt_deg : float
        Largest angle of body z from the vertical, degrees.
    qp_nonconverged : int
        QPs that did not converge (each through the fallback).
    """

    scenario: str
    design: str
    plant: str
    completed: bool
    message: str
    rmse_steady: tuple[float, float, float] | None
    max_true_tilt_deg: float
    qp_nonconverged: int


def run_realistic(*, scenarios: Sequence[str] | None = None,
                  designs: dict[str, list[str]] | None = None, duration: float | None = None,
                  settings: Sequence[str] = (),
                  progress: Callable[[str], None] | None = None) -> list[RealisticRow]:
    """Each realistic scenario x design of ``lagmpc robustness``, on our nonlinear plant and in
    RotorPy.

    Both plants get the scenario's own motor lag, plant delay (``simulation.delay_steps``),
    mass/inertia mismatch, sensors and Kalman filter (ours in both: they sit between plant and
    controller) and one wind: ``wind.*`` (constant wind + Dryden gusts, the same realisation
    for the same seed) with ``wind.drag_coefficient`` (RotorPy: its rotor-drag model mapped by
    :func:`~lagmpc_quadrotor.rotorpy.aero_from_linear_drag`). RotorPy integrates at
    :data:`SOLVER_SETTINGS`.

    Parameters
    ----------
    scenarios : sequence of str, optional
        Default :data:`lagmpc_quadrotor.studies.robustness.SCENARIOS`.
    designs : dict, optional
        Name -> settings; default :data:`lagmpc_quadrotor.studies.robustness.DESIGNS`.
    duration : float, optional
        Flight time, s (default each scenario's own).
    settings : sequence of str
        Extra ``KEY=VALUE`` overrides for every run.
    """
    from .robustness import DESIGNS as ROBUST
    from .robustness import SCENARIOS as REALISTIC

    scenarios = REALISTIC if scenarios is None else tuple(scenarios)
    designs = ROBUST if designs is None else designs
    extra = list(settings) + ([] if duration is None else [f"duration={float(duration)}"])
    rows = []
    for sc in scenarios:
        for name, sets in designs.items():
            for plant in ("nonlinear", "rotorpy"):
                if progress is not None:
                    progress(f"realistic: {sc} / {name} / {plant}")
                plant_sets = [f"plant={plant}"] + (list(SOLVER_SETTINGS)
                                                    if plant == "rotorpy" else [])
                r = run(reference_step(load_scenario(sc, settings=[*sets, *plant_sets, *extra]),
                                        extra))
                ok = bool(r.result.success)
                m = r.metrics
                rmse = None
                if ok and m.rmse_steady is not None:
                    x, y, z = (float(v) for v in m.rmse_steady[:3])
                    rmse = (x, y, z)
                rows.append(RealisticRow(sc, name, plant, ok, r.result.message, rmse,
                                         r.max_true_tilt_deg, int(m.qp_nonconverged)))
    return rows


def realistic_markdown(rows: Sequence[RealisticRow]) -> str:
    """The side-by-side table: one line per scenario x design, ours | RotorPy."""
    by = {(r.scenario, r.design, r.plant): r for r in rows}
    lines = ["| scenario | design | completed? ours / RotorPy "
             "| steady RMSE x / y / z [cm] ours | steady RMSE x / y / z [cm] RotorPy "
             "| max true tilt [°] ours / RotorPy | QP non-conv. ours / RotorPy |",
             "|---|---|---|---|---|---|---|"]

    def done(r: RealisticRow | None) -> str:
        if r is None:
            return "-"
        if r.completed:
            return "yes"
        m = re.search(r"at t = ([0-9.eE+-]+) s", r.message)
        what = "flipped" if "flipped" in r.message else r.message.split(" at t = ")[0]
        return f"**no** ({what}{f' at {m.group(1)} s' if m else ''})"

    def rmse(r: RealisticRow | None) -> str:
        if r is None or r.rmse_steady is None:
            return "–"
        return " / ".join(f"{100 * v:.2f}" for v in r.rmse_steady)

    def num(r: RealisticRow | None, f: str) -> str:
        return "-" if r is None else f.format(r)

    for sc, d in dict.fromkeys((r.scenario, r.design) for r in rows):
        a, b = by.get((sc, d, "nonlinear")), by.get((sc, d, "rotorpy"))
        lines.append(
            f"| {sc} | {d} | {done(a)} / {done(b)} | {rmse(a)} | {rmse(b)} | "
            f"{num(a, '{0.max_true_tilt_deg:.1f}')} / {num(b, '{0.max_true_tilt_deg:.1f}')} | "
            f"{num(a, '{0.qp_nonconverged}')} / {num(b, '{0.qp_nonconverged}')} |")
    return "\n".join(lines) + "\n"

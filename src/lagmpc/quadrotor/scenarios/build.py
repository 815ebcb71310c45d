"""Scenario configuration -> controller, plant and trajectory -> a finished run."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...constraints import InputBounds, StateBound
from ...control.baselines import ClippedMPC, LQRController
from ...control.laguerre_mpc import LaguerreMPC
from ...control.types import SolverSettings
from ...sim.metrics import RunMetrics, compute_metrics
from ...sim.plant import LinearPlant
from ...sim.simulate import SimulationResult, simulate
from ..dynamics import QuadrotorPlant
from ..limits import InputLimitPolicy, input_bounds
from ..linearize import State, discrete_hover_model
from ..params import QuadrotorParams
from ..trajectories import Trajectory, make_trajectory

__all__ = ["ScenarioRun", "build", "rotorpy_plant", "run", "scenario_input_bounds",
           "state_bounds"]

TRACKED = (0, 1, 2)
"""Output channels whose tracking errors the scenarios report: x, y, z."""


@dataclass(frozen=True, eq=False)
class ScenarioRun:
    """A finished scenario run."""

    config: dict[str, Any]
    params: QuadrotorParams
    bounds: InputBounds
    trajectory: Trajectory
    result: SimulationResult
    metrics: RunMetrics

    @property
    def max_tilt_deg(self) -> float:
        """Largest roll or pitch angle over the run, degrees."""
        return float(np.rad2deg(np.abs(self.result.states[:, State.TILT]).max()))

    @property
    def tilt_excess_deg(self) -> float:
        """Largest excess of roll/pitch over ``limits.tilt_deg`` (0 when met or no limit)."""
        lim = float(self.config["limits"]["tilt_deg"])
        return max(0.0, self.max_tilt_deg - lim) if lim > 0 else 0.0


def state_bounds(cfg: Mapping[str, Any]) -> list[StateBound]:
    """Soft bounds from ``limits``: tilt (roll and pitch), vertical speed, altitude band.

    A value of 0 switches a limit off (``z_min = z_max = 0`` means no altitude band).
    """
    lim = cfg["limits"]
    common: dict[str, Any] = {"soft": True, "penalty": float(lim["penalty"]),
              "quadratic_penalty": float(lim["quadratic_penalty"]),
              "instants": range(1, int(lim["instants"]) + 1)}
    out: list[StateBound] = []
    E = np.eye(State.N)
    if lim["tilt_deg"] > 0:
        t = float(np.deg2rad(lim["tilt_deg"]))
        out.append(StateBound(G=E[State.TILT], lower=-t, upper=t, names=("roll", "pitch"),
                              **common))
    if lim["vz_max"] > 0:
        v = float(lim["vz_max"])
        out.append(StateBound(G=E[[State.ZD]], lower=-v, upper=v, names=("vz",), **common))
    if lim["z_min"] != 0 or lim["z_max"] != 0:
        out.append(StateBound(G=E[[State.Z]], lower=float(lim["z_min"]), upper=float(lim["z_max"]),
                              names=("z",), **common))
    return out


def scenario_input_bounds(cfg: Mapping[str, Any]) -> InputBounds:
    """The hard input bounds of a validated configuration (eqs. 45-47 under its policy)."""
    lim = cfg["limits"]
    policy = InputLimitPolicy(rate_fraction=lim["rate_fraction"],
                              paper_yaw_rate_limit=lim["paper_yaw_rate_limit"])
    return input_bounds(QuadrotorParams(**cfg["vehicle"]), policy)


def build(cfg: Mapping[str, Any]) -> tuple[Any, Any, Trajectory, QuadrotorParams]:
    """Controller, plant, trajectory and vehicle parameters of a validated configuration."""
    params = QuadrotorParams(**cfg["vehicle"])
    bounds = scenario_input_bounds(cfg)
    c = cfg["controller"]
    model = discrete_hover_model(params, c["dt"])
    Qy = np.diag(np.asarray(c["output_weights"], dtype=float))
    if c["kind"] == "lqr":
        ctrl: Any = LQRController(model, Qy, c["r_u"], bounds)
    else:
        solver = SolverSettings(method=c["solver"], max_sweeps=int(c["max_sweeps"]),
                                tol=c["tol"], on_failure=c["on_failure"])
        clipped = c["kind"] == "clipped"
        mpc = LaguerreMPC(model, a=c["a"], N=int(c["N"]), Np=int(c["Np"]), Q=Qy,
                          R=c["r_u"], alpha=c["alpha"],
                          input_bounds=None if clipped else bounds,
                          state_bounds=() if clipped else state_bounds(cfg),
                          constraint_instants=int(c["constraint_instants"]),
                          preview=c["preview"], solver=solver)
        if clipped:
            ctrl = ClippedMPC(mpc, bounds)
        elif c["backend"] == "compiled":
            from ...control.compiled import CompiledMPC

            ctrl = CompiledMPC(mpc)
        elif c["backend"] == "c":  # the generated C step, built once into the user's cache
            from ...codegen import CController

            ctrl = CController(mpc)
        else:
            ctrl = mpc
    if cfg["plant"] == "linear":
        plant: Any = LinearPlant(model)
    elif cfg["plant"] == "rotorpy":
        plant = rotorpy_plant(cfg, params)
    else:
        sim = cfg["simulation"]
        plant = QuadrotorPlant(params, c["dt"], substeps=int(sim["substeps"]),
                               external_force=sim["external_force"],
                               external_torque=sim["external_torque"])
    return ctrl, plant, make_trajectory(cfg["trajectory"]), params


def rotorpy_plant(cfg: Mapping[str, Any], params: QuadrotorParams) -> Any:
    """The RotorPy plant of a validated configuration (``plant = "rotorpy"``).

    ``rotorpy.aero`` switches RotorPy's drag model on with ``rotorpy.drag`` (parasitic
    ``c_D``) and ``rotorpy.rotor_drag`` (``k_d, k_z``); ``rotorpy.wind`` is a constant wind
    (m/s, NED). Our plant's ``simulation.external_force/torque`` have no RotorPy equivalent
    and must be zero; ``simulation.substeps`` does not apply (RotorPy integrates adaptively
    to ``rotorpy.rtol/atol``).

    Raises
    ------
    ValueError
        Non-zero external force/torque; ``vehicle.motor_time_constant = 0`` (RotorPy needs a
        motor lag > 0).
    ImportError
        RotorPy is not installed (``pip install 'lagmpc[rotorpy]'``).
    """
    from ...integrations.rotorpy import RotorPyAero, RotorPyPlant

    sim, rp = cfg["simulation"], cfg["rotorpy"]
    if any(sim["external_force"]) or any(sim["external_torque"]):
        raise ValueError("simulation.external_force/torque are not supported with "
                         "plant = 'rotorpy'; use rotorpy.wind with rotorpy.aero = true")
    if not params.motor_time_constant > 0:
        raise ValueError("plant = 'rotorpy' needs vehicle.motor_time_constant > 0 (RotorPy's "
                         "motor model divides by it), e.g. --set vehicle.motor_time_constant=0.005")
    aero = None
    if rp["aero"]:
        aero = RotorPyAero(c_D=tuple(rp["drag"]), k_d=rp["rotor_drag"][0],
                           k_z=rp["rotor_drag"][1])
    wind = rp["wind"] if any(rp["wind"]) else None
    return RotorPyPlant(params, cfg["controller"]["dt"], aero=aero, wind=wind,
                        rtol=rp["rtol"], atol=rp["atol"])


def _flipped(X: np.ndarray) -> str | None:
    """The vehicle is lost once roll or pitch passes 90 degrees."""
    if abs(X[State.PHI]) > np.pi / 2 or abs(X[State.THETA]) > np.pi / 2:
        return "roll or pitch beyond 90 degrees (flipped)"
    return None


def run(cfg: Mapping[str, Any], *, progress: Callable[[int, int], None] | None = None
        ) -> ScenarioRun:
    """Build and simulate a configuration; the vehicle starts at rest at the origin."""
    mpc, plant, traj, params = build(cfg)
    bounds = scenario_input_bounds(cfg)
    result = simulate(mpc, plant, traj.outputs, duration=cfg["duration"], progress=progress,
                      divergence_threshold=1e3, diverged=_flipped)
    metrics = compute_metrics(result, bounds, channels=TRACKED,
                              transient=cfg["metrics"]["transient"])
    return ScenarioRun(dict(cfg), params, bounds, traj, result, metrics)

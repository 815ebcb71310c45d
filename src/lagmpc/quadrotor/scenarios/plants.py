"""The plants a scenario flies: linear, nonlinear (with wind, gusts, delay) or RotorPy."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ...actuators import with_actuators
from ...sim.feedback import DelayedPlant
from ...sim.plant import LinearPlant
from ..dynamics import QuadrotorPlant
from ..linearize import State, discrete_hover_model, hover_linearization
from ..params import QuadrotorParams
from ..wind import DrydenGusts, WindField

__all__ = ["build_plant", "plant_params", "rotorpy_plant", "run_seed"]


def plant_params(cfg: Mapping[str, Any]) -> QuadrotorParams:
    """The simulated vehicle: ``vehicle`` with ``mismatch`` scales on mass and inertia."""
    v = dict(cfg["vehicle"])
    mm = cfg["mismatch"]
    v["mass"] = v["mass"] * mm["mass_scale"]
    for k in ("I_xx", "I_yy", "I_zz"):
        v[k] = v[k] * mm["inertia_scale"]
    return QuadrotorParams(**v)


def build_plant(cfg: Mapping[str, Any], params: QuadrotorParams) -> Any:
    """The plant of ``plant`` (with ``simulation.delay_steps`` of input delay)."""
    c, sim = cfg["controller"], cfg["simulation"]
    if cfg["plant"] == "linear":
        # the linear plant is the design model of the true vehicle: lag, no delay line
        pp = plant_params(cfg)
        A, B, _ = hover_linearization(pp)
        tau_p = float(cfg["vehicle"]["motor_time_constant"])
        lin = with_actuators(discrete_hover_model(pp, c["dt"]), tau_p, 0, continuous=(A, B))
        plant: Any = LinearPlant(lin)
        if lin.n_states != State.N:
            plant = _TruncatedState(plant)
    elif cfg["plant"] == "rotorpy":
        plant = rotorpy_plant(cfg, plant_params(cfg))
    else:
        w = cfg["wind"]
        gusts = None
        if any(x > 0 for x in w["gust_sigma"]):
            V = max(1.0, float(np.linalg.norm(w["velocity"])))
            gusts = DrydenGusts(w["gust_sigma"], w["gust_length"], V, c["dt"],
                                seed=run_seed(cfg, int(w["seed"])))
        wind = (WindField(np.asarray(w["velocity"], float), gusts)
                if gusts is not None or any(w["velocity"]) else None)
        plant = QuadrotorPlant(plant_params(cfg), c["dt"], substeps=int(sim["substeps"]),
                               external_force=sim["external_force"],
                               external_torque=sim["external_torque"],
                               drag_coefficient=float(w["drag_coefficient"]), wind=wind,
                               hover_thrust=params.weight)
    if int(sim["delay_steps"]) > 0:
        plant = DelayedPlant(plant, int(sim["delay_steps"]))
    return plant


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


class _TruncatedState:
    """A linear plant with lag states, reporting only the 12 vehicle states."""

    def __init__(self, inner: LinearPlant) -> None:
        self.inner = inner
        self.dt = inner.dt

    def reset(self, x0: Any = None) -> None:
        self.inner.reset(None if x0 is None else np.concatenate(
            [x0, np.zeros(self.inner.model.n_states - State.N)]))

    @property
    def state(self) -> np.ndarray:
        return self.inner.state[:State.N]

    @property
    def actuator_wrench(self) -> np.ndarray:
        """The lag states (delivered thrust deviation and torques)."""
        return self.inner.state[State.N:State.N + 4]

    @property
    def last_applied(self) -> np.ndarray:
        return self.inner.last_applied

    @property
    def saturated_steps(self) -> int:
        return 0

    def step(self, u: Any) -> np.ndarray:
        self.inner.step(u)
        return self.state


def run_seed(cfg: Mapping[str, Any], own: int) -> int:
    """The seed of one random stream of a run: its own key (``wind.seed``, ``sensors.seed``)
    when ``simulation.seed`` is 0, else derived from both (campaigns set
    ``simulation.seed`` per run, so every run draws fresh gusts and noise)."""
    base = int(cfg["simulation"]["seed"])
    if base == 0:
        return own
    return int(np.random.SeedSequence([base, own]).generate_state(1)[0])

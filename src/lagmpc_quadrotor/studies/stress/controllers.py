"""The stress protocol's controllers: the baselines and our published designs, each as a
RotorPy controller told the benchmark vehicle's nominal parameters.

Every controller gets the same information: RotorPy's true state (position, velocity,
attitude quaternion, body rates) and the rotor speeds in it (the motor-noisy speeds, as ESC
telemetry); no sensor noise and no estimator. INDI reads the body rates as its gyro and the
rotor speeds for its actuator feedback; our actuator-aware designs read their lag states from
the rotor speeds (:class:`~lagmpc_quadrotor.rotorpy.RotorTelemetry`).

Baselines (RotorPy's rate, 100 Hz): ``se3`` RotorPy's ``SE3Control`` (its default gains),
``geo-i`` Goodarzi's geometric control with integral action, ``indi`` INDI under Lee's position
loop, ``l1`` the L1-geometric controller; the benchmark's gains and parameters
(:mod:`lagmpc_quadrotor.rotorpy.baselines`).

Our designs: the five of the README's robustness table
(:data:`~lagmpc_quadrotor.studies.designs.ROBUSTNESS_DESIGNS`) with
``controller.delay_steps = 0`` (the protocol has no computation delay except in the ``delay``
experiment, where none of the controllers models it), the compiled step, and the trial's tilt
limit on roll and pitch and on the true-tilt cone. Designing one costs more than a trial, so
each worker keeps its designs (:func:`controller`) and resets them before every trial.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

from ...rotorpy import LagMPCController, RotorTelemetry, rotor_order
from ...rotorpy.baselines import (
    GeometricIntegralController,
    INDIController,
    L1GeometricController,
)
from ..designs import ROBUSTNESS_DESIGNS
from .references import StressReference
from .vehicle import benchmark_params, benchmark_quad_params

__all__ = ["BASELINES", "CONTROLLERS", "DESIGNS", "LABELS", "ROBUST", "controller", "design",
           "design_settings", "label", "parse_controller"]

BASELINES = ("se3", "geo-i", "indi", "l1")
"""The opponents."""
DESIGNS = ("paper", "aware", "fast-aware", "robust", "robust-preview")
"""Our published designs."""
CONTROLLERS = BASELINES + DESIGNS
ROBUST = "robust-preview"
"""The design the targets are about: the robust fast-rate design with reference preview."""
LABELS = {
    "se3": "SE3 (RotorPy)",
    "geo-i": "geometric + integral",
    "indi": "INDI",
    "l1": "L1-geometric",
    "paper": "paper",
    "aware": "aware (dt 0.1)",
    "fast-aware": "fast-rate aware (dt 0.02)",
    "robust": "fast-rate robust (N 6, a 0.9)",
    "robust-preview": "fast-rate robust + preview",
}
"""Table and legend names."""
_ROBUSTNESS_NAME = {
    "paper": "paper",
    "aware": "aware (dt 0.1, d 1)",
    "fast-aware": "fast-rate aware (dt 0.02, d 1)",
    "robust": "fast-rate robust (N 6, a 0.9)",
    "robust-preview": "fast-rate robust + preview",
}

_LOCAL = threading.local()


def parse_controller(name: str) -> tuple[str, float | None]:
    """``(roster name, tilt limit override in deg or None)`` of a controller name: one of
    :data:`CONTROLLERS`, or ``DESIGN@TILT`` (one of our designs flown with its tilt limit at
    ``TILT`` degrees whatever the experiment).

    Raises
    ------
    ValueError
        An unknown name, a tilt override on a baseline or outside (0, 90).
    """
    base, sep, tilt = str(name).partition("@")
    if base not in CONTROLLERS:
        raise ValueError(f"Parameter name must be one of {', '.join(CONTROLLERS)} (or "
                         f"DESIGN@TILT), got {name!r}")
    if not sep:
        return base, None
    try:
        t = float(tilt)
    except ValueError as exc:
        raise ValueError(f"Parameter name {name!r}: the tilt after '@' must be a number") from exc
    if base not in DESIGNS or not 0 < t < 90:
        raise ValueError(f"Parameter name {name!r}: a tilt override needs one of our designs "
                         "and a limit in (0, 90) deg")
    return base, t


def label(name: str) -> str:
    """The table and legend name of a controller (with its tilt override, if any)."""
    base, tilt = parse_controller(name)
    return LABELS[base] if tilt is None else f"{LABELS[base]}, tilt {tilt:g}°"


def design_settings(name: str, tilt_deg: float) -> list[str]:
    """The scenario settings of our design ``name`` on the benchmark vehicle with tilt limit
    ``tilt_deg`` (deg)."""
    if name not in DESIGNS:
        raise ValueError(f"Parameter name must be one of {', '.join(DESIGNS)}, got {name!r}")
    p = benchmark_params()
    vehicle = [f"vehicle.{f.name}={getattr(p, f.name)!r}".replace("'", '"')
               for f in dataclasses.fields(p)]
    design = [("controller.delay_steps=0" if s.startswith("controller.delay_steps=") else s)
              for s in ROBUSTNESS_DESIGNS[_ROBUSTNESS_NAME[name]]]
    return [*vehicle, *design, f"limits.tilt_deg={float(tilt_deg)}",
            f"limits.tilt_cone_deg={float(tilt_deg)}", "controller.backend='compiled'"]


def design(name: str, tilt_deg: float, reference: StressReference, *,
           settings: tuple[str, ...] = ()) -> LagMPCController:
    """Our design ``name`` (:data:`DESIGNS`) on the benchmark vehicle as a RotorPy controller,
    designed now (not cached).

    Parameters
    ----------
    name : str
    tilt_deg : float
        Tilt limit on roll, pitch and the cone, deg.
    reference : StressReference
        Its preview windows' source.
    settings : tuple of str
        ``KEY=VALUE`` scenario settings applied after the design's (a diagnostic variant,
        e.g. ``("controller.N=10",)``).
    """
    from lagmpc.sim.feedback import MappedStateController

    from ...scenarios import load_scenario
    from ...scenarios.build import design_controller, design_model
    from ...vehicle.linearize import State, discrete_hover_model
    from ...vehicle.sensors import QuadrotorStateProvider

    params = benchmark_params()
    cfg = load_scenario("paper-circle", settings=[*design_settings(name, tilt_deg), *settings])
    model, layout = design_model(cfg)
    mpc = design_controller(cfg, model)
    dt = float(cfg["controller"]["dt"])
    order = rotor_order(params, benchmark_quad_params())
    telemetry = RotorTelemetry(params, rotor_order=order)
    inner: Any = mpc
    if layout.n_states != State.N:  # lag (and delay) states: built by the provider
        inner = MappedStateController(mpc, discrete_hover_model(params, dt),
                                      QuadrotorStateProvider(layout, plant=telemetry))
    return LagMPCController(inner, params, reference, dt=dt, rotor_order=order,
                            telemetry=telemetry)


def controller(name: str, reference: StressReference, *, tilt_deg: float,
               quad_params: dict[str, Any] | None = None) -> Any:
    """A RotorPy controller ``name`` (:data:`CONTROLLERS`), reset, for ``reference``.

    Parameters
    ----------
    name : str
        :data:`CONTROLLERS` or ``DESIGN@TILT`` (:func:`parse_controller`).
    reference : StressReference
        Our designs build their preview windows from it.
    tilt_deg : float
        Our designs' tilt limit, deg, unless the name overrides it (designs are cached per
        ``(name, tilt)``).
    quad_params : dict, optional
        What the baselines are told (default the nominal benchmark vehicle).
    """
    qp = benchmark_quad_params() if quad_params is None else quad_params
    name, tilt = parse_controller(name)
    tilt_deg = tilt_deg if tilt is None else tilt
    if name == "se3":
        from rotorpy.controllers.quadrotor_control import SE3Control

        return SE3Control(qp)
    if name == "geo-i":
        return GeometricIntegralController(qp)
    if name == "indi":
        return INDIController(qp)
    if name == "l1":
        return L1GeometricController(qp)
    cache = getattr(_LOCAL, "designs", None)
    if cache is None:
        cache = _LOCAL.designs = {}
    key = (name, round(float(tilt_deg), 6))
    ctrl = cache.get(key)
    if ctrl is None:
        ctrl = cache[key] = design(name, float(tilt_deg), reference)
    ctrl.reference = reference.outputs
    ctrl.reset()
    return ctrl

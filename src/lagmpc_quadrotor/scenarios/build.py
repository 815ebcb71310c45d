"""Scenario configuration -> controller, plant and trajectory -> a finished run."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagmpc.actuators import ActuatorLayout, actuator_layout, with_actuators
from lagmpc.constraints import InputBounds, StateBound
from lagmpc.control.baselines import ClippedMPC, LQRController
from lagmpc.control.flight import FlightController
from lagmpc.control.laguerre_mpc import LaguerreMPC
from lagmpc.control.types import SolverSettings
from lagmpc.estimation import KalmanFilter, with_disturbances
from lagmpc.model import DiscreteModel
from lagmpc.sim.feedback import MappedStateController, MeasuredController
from lagmpc.sim.metrics import RunMetrics, compute_metrics
from lagmpc.sim.simulate import SimulationResult, simulate

from ..trajectories import Trajectory, make_trajectory
from ..vehicle.commands import rotor_speed_map
from ..vehicle.limits import InputLimitPolicy, input_bounds
from ..vehicle.linearize import Input, State, discrete_hover_model, hover_linearization
from ..vehicle.params import QuadrotorParams
from ..vehicle.sensors import Measurement, QuadrotorSensors, QuadrotorStateProvider
from .config import ConfigError, check_consistency
from .plants import build_plant, plant_params, rotorpy_plant, stream_seed

__all__ = ["ScenarioRun", "build", "design_model", "flight_controller", "plant_params",
           "rotorpy_plant", "run",
           "scenario_input_bounds", "state_bounds", "tilt_cone_rows", "true_tilt_deg"]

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
    def max_true_tilt_deg(self) -> float:
        """Largest angle between body z and the vertical, ``acos(cos phi cos theta)``, deg."""
        return float(true_tilt_deg(self.result.states).max())

    @property
    def tilt_excess_deg(self) -> float:
        """Largest excess of roll/pitch over ``limits.tilt_deg`` (0 when met or no limit)."""
        lim = float(self.config["limits"]["tilt_deg"])
        return max(0.0, self.max_tilt_deg - lim) if lim > 0 else 0.0


def true_tilt_deg(states: Any) -> np.ndarray:
    """Tilt of body z from the vertical, ``acos(cos phi cos theta)`` in degrees, per row."""
    X = np.atleast_2d(np.asarray(states, dtype=float))
    c = np.clip(np.cos(X[:, State.PHI]) * np.cos(X[:, State.THETA]), -1.0, 1.0)
    return np.rad2deg(np.arccos(c))


def tilt_cone_rows(tilt_deg: float, faces: int) -> np.ndarray:
    """Rows of the inner polygon ``G @ [phi, theta] <= 1`` of the tilt cone, one per face.

    The true tilt satisfies ``cos(tilt) = cos(phi) cos(theta)``; its sub-level set
    ``{tilt <= t}`` contains the disc ``phi^2 + theta^2 <= t^2`` (since
    ``cos phi cos theta >= cos sqrt(phi^2 + theta^2)`` for ``|phi|, |theta| < pi/2``), and the
    regular ``faces``-gon inscribed in that disc (faces' normals at ``2 pi i / faces``,
    offset ``t cos(pi / faces)``) is inside it: an inner approximation. Returns shape
    (faces, 2), scaled so each row's bound is 1.
    """
    t = float(np.deg2rad(tilt_deg))
    ang = 2 * np.pi * np.arange(int(faces)) / int(faces)
    return np.column_stack([np.cos(ang), np.sin(ang)]) / (t * np.cos(np.pi / int(faces)))


def state_bounds(cfg: Mapping[str, Any], n_states: int = State.N) -> list[StateBound]:
    """Soft bounds from ``limits``: tilt (roll and pitch), vertical speed, altitude band, and
    the true-tilt cone (polygon of :func:`tilt_cone_rows`).

    A value of 0 switches a limit off (``z_min = z_max = 0`` means no altitude band).
    ``n_states`` is the design model's state count (the rows are padded with zeros for
    actuator and delay states).
    """
    out = _state_bounds12(cfg)
    lim = cfg["limits"]
    if lim["tilt_cone_deg"] > 0:
        G = np.zeros((int(lim["tilt_cone_faces"]), State.N))
        G[:, State.TILT] = tilt_cone_rows(lim["tilt_cone_deg"], int(lim["tilt_cone_faces"]))
        out.append(StateBound(G=G, upper=1.0, soft=True, penalty=float(lim["penalty"]),
                              quadratic_penalty=float(lim["quadratic_penalty"]),
                              instants=range(1, int(lim["instants"]) + 1),
                              names=tuple(f"cone{i}" for i in range(G.shape[0]))))
    if n_states != State.N:
        out = [StateBound(G=np.hstack([b.G, np.zeros((b.G.shape[0], n_states - State.N))]),
                          lower=b.lower, upper=b.upper, soft=b.soft, penalty=b.penalty,
                          quadratic_penalty=b.quadratic_penalty, instants=b.instants,
                          names=b.names) for b in out]
    return out


def _state_bounds12(cfg: Mapping[str, Any]) -> list[StateBound]:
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


def design_time_constant(cfg: Mapping[str, Any]) -> float:
    """The lag time constant the controller designs for, s (0 unless actuator-aware)."""
    c = cfg["controller"]
    if not c["actuator_aware"]:
        return 0.0
    t = float(c["design_time_constant"])
    return float(cfg["vehicle"]["motor_time_constant"]) if t < 0 else t


def design_model(cfg: Mapping[str, Any]) -> tuple[DiscreteModel, ActuatorLayout]:
    """The controller's model: the hover model, with thrust/torque lags if
    ``controller.actuator_aware`` and ``controller.delay_steps`` of delay.

    At hover a first-order rotor-speed lag ``tau_m w' = w_cmd - w`` gives, to first order,
    the same first-order lag on ``T`` and the torques (they are linear in ``w^2``, and
    ``delta(w^2) = 2 w_h delta w``), so the four inputs get the lag ``tau_m``.
    """
    params = QuadrotorParams(**cfg["vehicle"])
    c = cfg["controller"]
    base = discrete_hover_model(params, c["dt"])
    tau = design_time_constant(cfg)
    d = int(c["delay_steps"])
    A, B, _ = hover_linearization(params)
    return (with_actuators(base, tau, d, continuous=(A, B)),
            actuator_layout(base, tau, d))


def params_mass(cfg: Mapping[str, Any]) -> float:
    """The design (nominal) mass, kg."""
    return float(cfg["vehicle"]["mass"])


def _kalman(cfg: Mapping[str, Any], model: DiscreteModel, lay: ActuatorLayout,
            sensors: QuadrotorSensors) -> KalmanFilter:
    """The estimator of ``estimator.*`` on the design model: the sensors' measurements, and
    for offset-free estimation constant disturbances (``with_disturbances``) on the torque
    inputs and on the world force per unit mass (an acceleration, m/s^2, on each axis: it
    covers the thrust offset of a mass mismatch and a steady wind's drag), and a constant
    bias on each gyro rate."""
    e = cfg["estimator"]
    dt = model.dt
    H = np.zeros((Measurement.N, model.n_states))
    H[:, :State.N] = sensors.H
    torques = list(range(Input.TORQUES.start, Input.TORQUES.stop))
    di = torques if e["input_disturbances"] else []
    Ex = None  # the world force per unit mass, entering position and velocity
    if e["input_disturbances"]:
        Ex = np.zeros((model.n_states, 3))
        Ex[State.POSITION] = np.eye(3) * (dt * dt / 2)
        Ex[State.VELOCITY] = np.eye(3) * dt
    rates = list(range(Measurement.EULER_RATES.start, Measurement.EULER_RATES.stop))
    do = rates if e["rate_bias_states"] else []
    md, Hd = with_disturbances(model, input_disturbances=di, output_disturbances=do, H=H,
                               disturbance_matrix=Ex)
    sa, sw = float(e["accel_sigma"]), float(e["angular_accel_sigma"])
    w = np.full(md.n_states, 1e-12)
    w[State.POSITION] = (sa * dt * dt / 2) ** 2
    w[State.VELOCITY] = (sa * dt) ** 2
    w[State.ATTITUDE] = (sw * dt * dt / 2) ** 2
    w[State.EULER_RATES] = (sw * dt) ** 2
    w[lay.lag_slice] = float(e["lag_sigma"]) ** 2
    # the disturbance states follow the design states: [d_torques; d_force; d_rate_bias]
    n = model.n_states
    d_torque = slice(n, n + len(di))
    d_force = slice(d_torque.stop, d_torque.stop + (3 if di else 0))
    d_bias = slice(d_force.stop, d_force.stop + len(do))
    if di:
        sd = np.asarray(e["disturbance_sigma"], dtype=float)  # [force N, torques N m]
        w[d_torque] = sd[Input.TORQUES] ** 2  # torques, N m per sample
        w[d_force] = (sd[Input.THRUST] / params_mass(cfg)) ** 2  # force / nominal mass, m/s^2
    w[d_bias] = (np.deg2rad(0.01)) ** 2  # slow bias drift, rad/s per sample
    V = np.diag(np.maximum(sensors.sigma, 1e-9) ** 2)
    return KalmanFilter(md, np.diag(w), V, H=Hd, steady_state=e["kind"] == "kalman")


def build(cfg: Mapping[str, Any], *, controller: Any = None
          ) -> tuple[Any, Any, Trajectory, QuadrotorParams]:
    """Controller, plant, trajectory and vehicle parameters of a validated configuration.

    ``controller``, when given, is the designed controller to use instead of designing one
    from ``cfg`` (campaigns design once per distinct design and reuse it, see
    :mod:`lagmpc_quadrotor.scenarios.campaign_runner`); the plant, the sensors and the state
    provider are still built from ``cfg``, per run.

    With an actuator-aware or delay design, or an estimator, the controller is wrapped in a
    :class:`~lagmpc.sim.feedback.MappedStateController` whose provider builds its state
    (:class:`~lagmpc_quadrotor.vehicle.sensors.QuadrotorStateProvider`); with
    ``simulation.delay_steps`` the plant is a :class:`~lagmpc.sim.feedback.DelayedPlant`.

    Raises
    ------
    ConfigError
        When the settings are inconsistent (:func:`~.config.check_consistency`) or a
        constructor refuses their values (e.g. a vehicle whose rotors cannot lift it); the
        message is the constructor's, which names the parameter. The schema has checked
        every value's type before, so a ``TypeError`` here is a defect and propagates as
        such.
    """
    check_consistency(cfg)
    try:
        return _build(cfg, controller)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"The configuration cannot be built: {exc}") from exc


def _build(cfg: Mapping[str, Any], controller: Any
           ) -> tuple[Any, Any, Trajectory, QuadrotorParams]:
    params = QuadrotorParams(**cfg["vehicle"])
    model, layout = design_model(cfg)
    ctrl = controller if controller is not None else design_controller(cfg, model)
    plant = build_plant(cfg, params)
    if needs_state_provider(cfg):
        ctrl = _with_state_provider(cfg, ctrl, plant, model, layout,
                                    discrete_hover_model(params, cfg["controller"]["dt"]))
    return ctrl, plant, make_trajectory(cfg["trajectory"]), params


def needs_state_provider(cfg: Mapping[str, Any]) -> bool:
    """Whether the controller of ``cfg`` is fed by a state provider (an actuator-aware or
    delay design, or an estimator), i.e. has a whole flight controller
    (:func:`flight_controller`) beyond its step."""
    return (design_model(cfg)[1].n_states != State.N
            or cfg["estimator"]["kind"] != "none")


def design_controller(cfg: Mapping[str, Any], model: DiscreteModel) -> Any:
    """The controller of ``controller.kind`` and ``controller.backend``, designed on ``model``
    (the design model of :func:`design_model`)."""
    c = cfg["controller"]
    bounds = scenario_input_bounds(cfg)
    Qy = np.diag(np.asarray(c["output_weights"], dtype=float))
    if c["kind"] == "lqr":
        return LQRController(model, Qy, c["r_u"], bounds)
    solver = SolverSettings(method=c["solver"], max_sweeps=int(c["max_sweeps"]),
                            tol=c["tol"], on_failure=c["on_failure"])
    clipped = c["kind"] == "clipped"
    mpc = LaguerreMPC(model, a=c["a"], N=int(c["N"]), Np=int(c["Np"]), Q=Qy,
                      R=c["r_u"], alpha=c["alpha"],
                      input_bounds=None if clipped else bounds,
                      state_bounds=() if clipped else state_bounds(cfg, model.n_states),
                      constraint_instants=int(c["constraint_instants"]),
                      preview=c["preview"], solver=solver)
    if clipped:
        return ClippedMPC(mpc, bounds)
    if c["backend"] == "compiled":
        from lagmpc.control.compiled import CompiledMPC

        return CompiledMPC(mpc)
    if c["backend"] == "c":  # the generated C step, built once into the user's cache
        from lagmpc.codegen import CController

        return CController(mpc)
    if c["backend"] == "pil":  # the generated step, single precision, on an emulated M4F
        from lagmpc.codegen import PILController

        return PILController(mpc)
    return mpc


def _provider(cfg: Mapping[str, Any], plant: Any, model: DiscreteModel,
              layout: ActuatorLayout) -> QuadrotorStateProvider:
    """Sensors and a Kalman filter when an estimator is on, the plant's lag states and the
    controller's past commands for an actuator-aware design."""
    sensors = observer = None
    if cfg["estimator"]["kind"] != "none":
        s_ = cfg["sensors"]
        sensors = QuadrotorSensors(s_["position_sigma"],
                                   float(np.deg2rad(s_["attitude_sigma_deg"])),
                                   float(np.deg2rad(s_["rate_sigma_dps"])),
                                   np.deg2rad(s_["rate_bias_dps"]),
                                   seed=stream_seed(cfg, int(s_["seed"])))
        observer = _kalman(cfg, model, layout, sensors)
    return QuadrotorStateProvider(layout, plant, sensors, observer,
                                  lag_from_plant=cfg["estimator"]["lag_states"] == "plant")


def _with_state_provider(cfg: Mapping[str, Any], ctrl: Any, plant: Any, model: DiscreteModel,
                         layout: ActuatorLayout, model_out: DiscreteModel) -> Any:
    """``ctrl`` fed by the state provider of :func:`_provider`; with the C and PIL backends, the
    whole flight controller (filter, state assembly and step) in C, on the host or on the
    emulated Cortex-M4F, fed by the provider's measurements. A given whole flight controller
    (one with ``control(y, telemetry, r)``, e.g. built by :func:`flight_controller` from the
    same configuration) is fed the provider's measurements."""
    provider = _provider(cfg, plant, model, layout)
    if callable(getattr(ctrl, "control", None)):  # a whole flight controller, given
        return MeasuredController(ctrl, model_out, provider)
    backend = cfg["controller"]["backend"]
    if backend in ("c", "pil") and hasattr(ctrl, "mpc"):
        from lagmpc.codegen import CFlightController, PILFlightController

        flight = FlightController(ctrl.mpc, layout, observer=provider.observer,
                                  lag_source=provider.assembly.lag_source)
        target = (CFlightController(flight, precision=ctrl.precision) if backend == "c" else
                  PILFlightController(flight, precision=ctrl.precision,
                                      store_gram=ctrl.warm_dual_active_set))
        return MeasuredController(target, model_out, provider)
    return MappedStateController(ctrl, model_out, provider)


def flight_controller(cfg: Mapping[str, Any], *, mixer: bool = False) -> FlightController:
    """The whole flight controller of a validated configuration: its Laguerre MPC (reference
    backend), the state assembly of its provider (filter, lag source, delay line) and, with
    ``mixer``, the frame's rotor-speed map
    (:func:`~lagmpc_quadrotor.vehicle.commands.rotor_speed_map`).

    Raises
    ------
    ConfigError
        When the controller is not a Laguerre MPC (nothing to generate), or as :func:`build`.
    """
    if cfg["controller"]["kind"] != "laguerre":
        raise ConfigError(f"controller.kind = {cfg['controller']['kind']!r} has no online QP "
                          "to generate (use kind = 'laguerre')")
    check_consistency(cfg)
    cfg = {**cfg, "controller": {**cfg["controller"], "backend": "reference"}}
    try:
        params = QuadrotorParams(**cfg["vehicle"])
        model, layout = design_model(cfg)
        mpc = design_controller(cfg, model)
        provider = _provider(cfg, build_plant(cfg, params), model, layout)
        out = rotor_speed_map(params) if mixer else None  # the nominal vehicle's mixer
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"The configuration cannot be built: {exc}") from exc
    return FlightController(mpc, layout, observer=provider.observer,
                            lag_source=provider.assembly.lag_source, output_map=out)


def _flipped(X: np.ndarray) -> str | None:
    """The vehicle is lost once roll or pitch passes 90 degrees."""
    if abs(X[State.PHI]) > np.pi / 2 or abs(X[State.THETA]) > np.pi / 2:
        return "roll or pitch beyond 90 degrees (flipped)"
    return None


def run(cfg: Mapping[str, Any], *, progress: Callable[[int, int], None] | None = None,
        controller: Any = None, bounds: InputBounds | None = None) -> ScenarioRun:
    """Build and simulate a configuration; the vehicle starts at rest at the origin.

    ``controller`` (reset here before the run) replaces the one ``cfg`` would design, and
    ``bounds`` (default: those of ``cfg``) are the input bounds the metrics check, i.e. the
    bounds that controller was designed with.
    """
    mpc, plant, traj, params = build(cfg, controller=controller)
    if controller is not None:
        mpc.reset()
    bounds = scenario_input_bounds(cfg) if bounds is None else bounds
    result = simulate(mpc, plant, traj.outputs, duration=cfg["duration"], progress=progress,
                      divergence_threshold=1e3, diverged=_flipped)
    metrics = compute_metrics(result, bounds, channels=TRACKED,
                              transient=cfg["metrics"]["transient"])
    return ScenarioRun(dict(cfg), params, bounds, traj, result, metrics)

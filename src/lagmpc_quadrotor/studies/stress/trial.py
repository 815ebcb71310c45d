"""One stress trial: set up, fly in RotorPy, score; and the campaign runner around it.

:func:`fly_trial` flies a trial configuration (:data:`~.protocol.TRIAL_KEYS`) and returns the
flight and its scores; :func:`run_record` is the campaign runner
(:data:`~lagmpc_quadrotor.studies.stress.campaign.RUNNER`): the scores plus the median
controller step time. The vehicle starts as the benchmark's do: at rest at the origin, level,
with the rotors stopped (rotor speeds 0), onto a reference that may already be moving (the
circle). A flight stops early once it has failed: a flip, a RotorPy safety exit, or the error
bound broken in the steady window (its whole-trial RMSE is then over the flown part and is
not used in the tables, which average over successful trials).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...rotorpy.disturbed import DisturbedMultirotor
from ...rotorpy.flight import FlightRecord, fly
from .controllers import controller
from .metrics import score_flight
from .protocol import ERROR_BOUND, SIM_DT, TrialSetup, trial_setup
from .references import StressReference
from .vehicle import MOTOR_NOISE_STD, benchmark_quad_params

__all__ = ["TrialOutcome", "fly_trial", "rest_state", "run_record"]


def rest_state() -> dict[str, Any]:
    """RotorPy's state at rest at the origin, level, rotors stopped."""
    return {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.zeros(4)}


@dataclass(frozen=True, eq=False)
class TrialOutcome:
    """A flown trial.

    Attributes
    ----------
    setup : TrialSetup
    flight : FlightRecord
    scores : dict
        :func:`~.metrics.score_flight`'s columns.
    """

    setup: TrialSetup
    flight: FlightRecord
    scores: dict[str, Any]


def fly_trial(cfg: Mapping[str, Any], *, error_bound: float = ERROR_BOUND,
              motor_noise_std: float = MOTOR_NOISE_STD,
              make_controller: Callable[[StressReference, float], Any] | None = None
              ) -> TrialOutcome:
    """Fly the trial configuration ``cfg`` (see the module docstring).

    Parameters
    ----------
    cfg : mapping
        ``experiment``, ``intensity``, ``trajectory``, ``controller``, ``seed``.
    error_bound : float
        The success bound, m (the protocol's by default).
    motor_noise_std : float
        rad/s (the benchmark's by default).
    make_controller : callable, optional
        ``make_controller(reference, tilt_deg)``: a RotorPy controller to fly instead of
        ``cfg['controller']`` (yours, or a variant of ours: see
        :func:`~lagmpc_quadrotor.studies.stress.controllers.design`); it gets the trial's
        reference and our designs' tilt limit for the trial.
    """
    setup = trial_setup(cfg)
    believed = benchmark_quad_params()
    if make_controller is None:
        ctrl = controller(str(cfg["controller"]), setup.reference, tilt_deg=setup.tilt_deg,
                          quad_params=believed)
    else:
        ctrl = make_controller(setup.reference, setup.tilt_deg)
    vehicle = DisturbedMultirotor(setup.quad_params, initial_state=rest_state(), aero=True,
                                  efficiency=setup.efficiency, motor_noise_std=motor_noise_std,
                                  rng=setup.motor_rng)
    steady = setup.steady_from
    ref = setup.reference

    def terminate(t: float, state: Mapping[str, Any], flat: Mapping[str, Any]) -> str | None:
        if t >= steady - 1e-9:
            e = float(np.linalg.norm(np.asarray(state["x"]) - np.asarray(flat["x"])))
            if e > error_bound:
                return f"position error {e:.2f} m above {error_bound:g} m"
        return None

    disturbance = (setup.disturbance if setup.force is not None or setup.torque is not None
                   else None)
    rec = fly(vehicle, ctrl, ref.flat_output, initial_state=rest_state(),
              duration=setup.duration, dt=SIM_DT, wind=setup.wind, disturbance=disturbance,
              delay_steps=setup.delay_steps, terminate=terminate)
    scores = score_flight(rec, duration=setup.duration, steady_from=steady,
                          error_bound=error_bound, believed=believed)
    return TrialOutcome(setup, rec, scores)


def run_record(cfg: dict[str, Any], base: Mapping[str, Any], options: Mapping[str, Any]
               ) -> dict[str, Any]:
    """The campaign runner: the scores of the trial ``cfg`` and its timing.

    ``options`` carries the protocol's constants (:func:`~.protocol.protocol_options`); the
    error bound and the motor noise are read from it.
    """
    t0 = time.perf_counter()
    out = fly_trial(cfg, error_bound=float(options.get("error_bound", ERROR_BOUND)),
                    motor_noise_std=float(options.get("motor_noise_std", MOTOR_NOISE_STD)))
    rec = dict(out.scores)
    st = out.flight.step_time
    rec["time.step_median_us"] = float(np.median(st) * 1e6) if st.size else float("nan")
    rec["time.trial_s"] = time.perf_counter() - t0
    return rec

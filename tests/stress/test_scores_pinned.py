"""The success criterion and the RMSE definitions, pinned: these tests fail if either changes
silently (a changed definition must change these numbers and the docs that state them)."""

import math

import numpy as np
import pytest

from lagmpc_quadrotor.rotorpy.flight import FlightExit, FlightRecord
from lagmpc_quadrotor.studies.stress import protocol
from lagmpc_quadrotor.studies.stress.metrics import METRIC_KEYS, hover_model_error, score_flight
from lagmpc_quadrotor.studies.stress.vehicle import MOTOR_NOISE_STD, benchmark_quad_params


def _record(err, *, exit=FlightExit.COMPLETED, tilt_deg=0.0, dt=0.01):
    """A flight whose 3-D position error is ``err`` per sample, tilted about x."""
    err = np.asarray(err, float)
    n = err.size
    half = np.deg2rad(tilt_deg) / 2
    q = np.tile([math.sin(half), 0.0, 0.0, math.cos(half)], (n, 1))
    hover = math.sqrt(0.826 * 9.81 / (4 * 7.64e-6))
    return FlightRecord(t=dt * np.arange(n), x=np.column_stack([err, 0 * err, 0 * err]),
                        v=np.zeros((n, 3)), q=q, w=np.zeros((n, 3)),
                        rotor_speeds=np.full((n, 4), hover), x_ref=np.zeros((n, 3)),
                        cmd_motor_speeds=np.full((n - 1, 4), hover), step_time=np.zeros(n - 1),
                        exit=exit, message="")


def _score(rec, duration=5.0):
    return score_flight(rec, duration=duration, steady_from=protocol.STEADY_FROM,
                        error_bound=protocol.ERROR_BOUND, believed=benchmark_quad_params())


def test_protocol_constants():
    assert (protocol.DURATION, protocol.SIM_DT, protocol.STEADY_FROM, protocol.ERROR_BOUND,
            protocol.DEFAULT_TILT_DEG, MOTOR_NOISE_STD) == (5.0, 0.01, 2.0, 1.0, 35.0, 50.0)
    assert protocol.protocol_options() == {
        "protocol": 1, "duration": 5.0, "sim_dt": 0.01, "steady_from": 2.0,
        "error_bound": 1.0, "motor_noise_std": 50.0, "default_tilt_deg": 35.0,
        "speed_radius": 3.0, "speed_tilt_deg": 60.0}
    assert METRIC_KEYS == ("success", "completed", "exit", "message", "rmse", "rmse_steady",
                           "max_error_steady", "max_tilt_deg", "effort_N", "model_error",
                           "model_error_max", "flown_s")


def test_rmse_whole_trial_and_steady():
    # 1 m for the first 2 s (200 samples), then 0.1 m (301 samples, t = 2.00 .. 5.00)
    err = np.r_[np.ones(200), np.full(301, 0.1)]
    s = _score(_record(err))
    assert s["success"] and s["completed"]
    assert s["rmse"] == pytest.approx(math.sqrt((200 * 1.0 + 301 * 0.01) / 501), rel=1e-12)
    assert s["rmse_steady"] == pytest.approx(0.1, rel=1e-12)
    assert s["max_error_steady"] == pytest.approx(0.1)
    assert s["flown_s"] == pytest.approx(5.0)


def test_success_needs_the_bound_over_the_steady_window_only():
    err = np.r_[np.full(200, 5.0), np.full(301, 0.99)]  # a start-up above the bound is fine
    assert _score(_record(err))["success"]
    err = np.r_[np.zeros(300), [1.01], np.zeros(200)]  # one sample above it after 2 s is not
    assert not _score(_record(err))["success"]


def test_success_needs_the_whole_duration():
    assert not _score(_record(np.zeros(400)))["success"]  # ended at 3.99 s
    for ex in (FlightExit.FLIPPED, FlightExit.OVER_SPEED, FlightExit.OVER_SPIN,
               FlightExit.NON_FINITE, FlightExit.TERMINATED):
        s = _score(_record(np.zeros(501), exit=ex))
        assert not s["success"] and not s["completed"] and s["exit"] == ex.value


def test_tilt_effort_and_model_error():
    s = _score(_record(np.zeros(501), tilt_deg=30.0))
    assert s["max_tilt_deg"] == pytest.approx(30.0)
    assert s["effort_N"] == pytest.approx(0.0, abs=1e-9)  # hover commands: no effort
    # hover thrust, 30 deg of roll: a_lin = (0, -g 0.5236, 0), a_nl = (0, -g 0.5, g (cos 30 - 1))
    want = math.hypot(math.radians(30) - 0.5, math.cos(math.radians(30)) - 1)
    assert s["model_error"] == pytest.approx(want, rel=1e-9)
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    assert hover_model_error(q, np.array([8.1]), 0.826)[0] == pytest.approx(0.0, abs=1e-12)

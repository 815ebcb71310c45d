"""Lee, Leok, McClamroch 2010: the attitude error of the attitude-controlled flight mode decays
exponentially from almost any attitude (the paper's Prop. 1: Psi < 2), and the position loop
tracks with zero steady error."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from flight_helpers import (
    axis_angle,
    circle_flat,
    fly_reference,
    hover_flat,
    hover_state,
    hummingbird,
    psi_of,
)

from lagmpc_quadrotor.rotorpy.baselines import GeometricController, GeometricGains
from lagmpc_quadrotor.rotorpy.baselines._so3 import rot_to_quat


class _HoldLevel:
    """The attitude-controlled flight mode: hold R_d = I at hover thrust."""

    def __init__(self, qp):
        self.c = GeometricController(qp)
        self.f = qp["mass"] * 9.81

    def update(self, t, state, flat):
        return self.c.attitude_update(t, state, np.eye(3), self.f)


def test_attitude_error_decays_exponentially_from_150_degrees():
    qp = hummingbird()
    q0 = rot_to_quat(axis_angle([1.0, 1.0, 0.0], np.deg2rad(150.0)))
    rec = fly_reference(qp, _HoldLevel(qp), hover_flat, 5.0, state=hover_state(qp, q=q0),
                        stop_at_flip=False)
    t, psi = rec.t, psi_of(rec, np.eye(3))
    assert rec.completed
    assert psi[0] > 1.86  # 1 - cos(150 deg): inside Lee's almost-global region (Psi < 2)
    late = t > 0.3
    assert np.all(psi[late] <= psi[0] * np.exp(-1.0 * (t[late] - 0.3)))
    assert psi[t >= 4.0].max() < 1e-6
    window = (t > 1.0) & (t < 3.0)
    assert np.polyfit(t[window], np.log(psi[window]), 1)[0] < -2.0  # log-linear decay


def test_zero_steady_error_on_the_nominal_circle():
    qp = hummingbird()
    rec = fly_reference(qp, GeometricController(qp), circle_flat, 8.0,
                        state=hover_state(qp, v=(0.0, 2 * np.pi * 0.2 * 2.0, 0.0)))
    e = rec.position_error
    assert rec.completed
    assert np.sqrt(np.mean(e[rec.t >= 5.0] ** 2)) < 1e-3


def test_benchmark_gains_scale_with_the_vehicle():
    from lagmpc_quadrotor.rotorpy.baselines import BENCH_INERTIA, BENCH_MASS, VehicleModel
    from lagmpc_quadrotor.studies.stress.vehicle import benchmark_quad_params

    g = GeometricGains.benchmark(VehicleModel.from_quad_params(benchmark_quad_params()))
    np.testing.assert_allclose(g.kx, [5, 5, 10])
    np.testing.assert_allclose(g.kR, [0.3, 0.3, 0.3])
    qp = hummingbird()
    h = GeometricGains.benchmark(VehicleModel.from_quad_params(qp))
    np.testing.assert_allclose(h.kx / qp["mass"], g.kx / BENCH_MASS)
    np.testing.assert_allclose(h.kW[2] / qp["Izz"], g.kW[2] / BENCH_INERTIA[2])

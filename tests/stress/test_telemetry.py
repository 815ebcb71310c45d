"""Rotor-speed telemetry: the delivered wrench through our mixer (oracle: RotorPy's allocation
on the same rotor speeds), -m g with the rotors stopped, read by LagMPCController each step."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from lagmpc_quadrotor.rotorpy import (
    RotorTelemetry,
    params_from_quad_params,
    rotor_order,
    wrench_from_rotorpy,
)
from lagmpc_quadrotor.studies.stress.vehicle import benchmark_quad_params


def test_wrench_is_rotorpys_allocation_in_our_frame():
    from rotorpy.vehicles.multirotor import Multirotor

    qp = benchmark_quad_params()
    p = params_from_quad_params(qp, frame="x")
    tel = RotorTelemetry(p, rotor_order=rotor_order(p, qp))
    w = np.array([480.0, 530.0, 505.0, 520.0])
    tel.read(w)
    TM = Multirotor(qp).f_to_TM @ (qp["k_eta"] * w**2)  # RotorPy: [T, M] FLU
    ours = wrench_from_rotorpy(TM[0], TM[1:], p)  # [T - m g, tau] FRD
    np.testing.assert_allclose(tel.actuator_wrench, ours, rtol=1e-9, atol=1e-12)
    tel.read(np.zeros(4))
    np.testing.assert_allclose(tel.actuator_wrench, [-p.weight, 0, 0, 0])
    with pytest.raises(ValueError, match="rotor_speeds"):
        tel.read(np.zeros(3))
    with pytest.raises(ValueError, match="rotor_order"):
        RotorTelemetry(p, rotor_order=(0, 0, 1, 2))


def test_lagmpc_controller_reads_the_telemetry():
    from lagmpc_quadrotor.rotorpy import LagMPCController
    from lagmpc_quadrotor.studies.stress.controllers import controller
    from lagmpc_quadrotor.studies.stress.references import Hover

    c = controller("fast-aware", Hover(), tilt_deg=35.0)
    assert isinstance(c, LagMPCController) and c.telemetry is not None
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]),
             "w": np.zeros(3), "rotor_speeds": np.full(4, 515.0)}
    c.update(0.0, state, Hover().flat_output(0.0))
    w = c.telemetry.actuator_wrench
    assert abs(w[0]) < 0.05 and np.allclose(w[1:], 0.0, atol=1e-12)
    with pytest.raises(TypeError, match="telemetry"):
        LagMPCController(c.controller, c.params, Hover(), telemetry=object())

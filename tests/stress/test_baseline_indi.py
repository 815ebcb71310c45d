"""Smeur, Chu, de Croon 2016: with the angular acceleration from the filtered gyro and the
actuator state from the filtered rotor speeds (the same filter), the INDI increment gives the
commanded angular acceleration whatever the unknown moment, so a constant moment leaves no
steady attitude error (plain PD keeps ``e_R = M / kR``)."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from flight_helpers import fly_reference, hover_flat, hummingbird

from lagmpc_quadrotor.rotorpy.baselines import GeometricController, INDIController
from lagmpc_quadrotor.rotorpy.baselines._so3 import rot_to_quat

FLAT = hover_flat(0.0)


def test_increment_gives_the_commanded_angular_acceleration():
    qp = hummingbird()
    c = INDIController(qp, kp_att=20.0, kd_att=8.0)  # rotors unsaturated
    J = c.model.inertia
    speeds = c.model.hover_speed * (1.0 + 0.05 * np.random.default_rng(1).standard_normal(4))
    alpha = np.array([0.8, -0.5, 0.3])  # the true W', rad/s^2
    w0 = np.array([0.2, -0.1, 0.05])
    for k in range(301):  # 3 s of a ramp in W: the filter settles on the slope
        t = 0.01 * k
        w = w0 + alpha * t
        state = {"x": np.zeros(3), "v": np.zeros(3), "q": rot_to_quat(np.eye(3)), "w": w,
                 "rotor_speeds": speeds}
        out = c.update(t, state, FLAT)
    tau_ext = J @ alpha - c.G @ speeds**2 + np.cross(w, J @ w)  # consistent with this motion
    w_dot_new = np.linalg.solve(J, c.G @ out["cmd_motor_speeds"] ** 2 + tau_ext
                                - np.cross(w, J @ w))
    np.testing.assert_allclose(c.last["w_dot_f"], alpha, rtol=1e-6)
    np.testing.assert_allclose(w_dot_new, c.last["nu"], rtol=1e-6, atol=1e-6)


def test_constant_moment_leaves_no_steady_attitude_error():
    qp = hummingbird()
    moment = np.array([0.02, -0.015, 0.005])
    errs = {}
    for name, ctrl in (("indi", INDIController(qp)), ("lee", GeometricController(qp))):
        rec = fly_reference(qp, ctrl, hover_flat, 5.0, torque=moment)
        assert rec.completed
        errs[name] = (np.linalg.norm(ctrl.last["eR"]), np.linalg.norm(ctrl.last["eW"]),
                      rec.position_error[-1])
    eR, eW, ex = errs["indi"]
    assert eR < 1e-3 and eW < 1e-3 and ex < 5e-3
    assert errs["lee"][0] > 0.03

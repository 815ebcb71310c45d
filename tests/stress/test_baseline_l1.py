"""Wu et al. 2023 (L1Quad): under a matched disturbance the piecewise-constant estimate
converges to it (to ``exp(As Ts)``, i.e. 1 % at Ts = 10 ms), the prediction error settles at
``-Phi Bbar sigma = O(Ts)``, and the compensation removes the tracking error that the baseline
geometric controller keeps under a model mismatch."""

import copy

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from flight_helpers import circle_flat, fly_reference, hover_flat, hover_state, hummingbird

from lagmpc_quadrotor.rotorpy.baselines import (
    GeometricController,
    L1GeometricController,
    L1Params,
)


def test_estimate_converges_to_the_matched_disturbance():
    qp = hummingbird()
    moment = np.array([0.02, -0.015, 0.005])
    force = np.array([0.0, 0.0, -0.6])  # along -b3 at hover: matched
    c = L1GeometricController(qp)
    rec = fly_reference(qp, c, hover_flat, 4.0, force=force, torque=moment)
    assert rec.completed
    np.testing.assert_allclose(c.sigma_m_hat[1:], moment, rtol=0.03, atol=1e-4)
    assert abs(c.sigma_m_hat[0] - force[2]) < 0.03 * abs(force[2])
    assert np.all(np.abs(c.sigma_um_hat) < 5e-3)
    Ts = 0.01
    phi_v = (np.exp(c.l1.as_v * Ts) - 1.0) / c.l1.as_v
    phi_w = (np.exp(c.l1.as_w * Ts) - 1.0) / c.l1.as_w
    z_ss = -np.concatenate([phi_v * force / qp["mass"],
                            phi_w * np.linalg.solve(c.model.inertia, moment)])
    np.testing.assert_allclose(c.z_tilde, z_ss, rtol=0.03, atol=2e-4)
    assert rec.position_error[-1] < 0.02


def test_compensation_reduces_the_error_under_mass_and_inertia_mismatch():
    qp = hummingbird()
    believed = copy.deepcopy(qp)
    for k in ("mass", "Ixx", "Iyy", "Izz"):
        believed[k] = 0.7 * qp[k]  # the controller believes a 30 % lighter vehicle
    s0 = hover_state(qp, v=(0.0, 2 * np.pi * 0.2 * 2.0, 0.0))
    out = {}
    for name, ctrl in (("lee", GeometricController(believed)),
                       ("l1", L1GeometricController(believed)),
                       ("l1quad", L1GeometricController(believed, l1=L1Params.l1quad_sitl()))):
        rec = fly_reference(qp, ctrl, circle_flat, 6.0, state=s0)
        e = rec.position_error
        out[name] = float(np.sqrt(np.mean(e[rec.t >= 2.0] ** 2)))
    assert out["lee"] > 0.1
    assert out["l1"] < 0.2 * out["lee"]
    assert out["l1quad"] < 0.5 * out["lee"]

"""Goodarzi, Lee, Lee 2015: the adaptive (integral) terms remove the steady error that Lee's
controller keeps under a constant force, a constant moment and a mass error, their estimates
converge to the disturbance, and the projection keeps the force estimate in its ball."""

import copy

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from flight_helpers import fly_reference, hover_flat, hummingbird

from lagmpc_quadrotor.rotorpy.baselines import (
    GeometricController,
    GeometricIntegralController,
    project,
)

F_EXT = np.array([0.30, -0.20, 0.40])  # N, world (the Hummingbird weighs 4.9 N)
M_EXT = np.array([0.010, -0.008, 0.004])  # N m, body


def _final_error(qp, ctrl, duration=20.0, force=F_EXT):
    rec = fly_reference(qp, ctrl, hover_flat, duration, force=force, torque=M_EXT)
    assert rec.completed
    return float(rec.position_error[-1])


def test_integral_terms_remove_the_offset_and_estimate_the_disturbance():
    qp = hummingbird()
    believed = copy.deepcopy(qp)
    believed["mass"] = 1.1 * qp["mass"]  # the controller believes 10 % too much mass
    plain = _final_error(qp, GeometricController(believed))
    c = GeometricIntegralController(believed)
    err = _final_error(qp, c)
    assert plain > 0.1  # the F / kx offset of Lee's law
    assert err < 2e-3
    # at equilibrium theta_x = F_ext + (m_believed - m) g e3 and theta_R = M_ext
    expected = F_EXT + (believed["mass"] - qp["mass"]) * 9.81 * np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(c.theta_x, expected, rtol=0.02, atol=5e-3)
    np.testing.assert_allclose(c.theta_R, M_EXT, rtol=0.05, atol=2e-4)


def test_projection_keeps_the_estimate_in_its_ball():
    qp = hummingbird()
    c = GeometricIntegralController(qp, bound_x=0.3)
    err = _final_error(qp, c, duration=8.0, force=np.array([1.0, 0.0, 0.0]))
    assert np.linalg.norm(c.theta_x) <= 0.3 + 1e-12
    assert err > 0.05  # a 0.3 N estimate cannot cancel 1 N


def test_projection_removes_only_the_outward_part_on_the_boundary():
    theta, y = np.array([2.0, 0.0, 0.0]), np.array([1.0, 1.0, 0.0])
    assert project(theta, y, 2.0) @ theta == pytest.approx(0.0)
    np.testing.assert_allclose(project(theta, -y, 2.0), -y)
    np.testing.assert_allclose(project(0.5 * theta, y, 2.0), y)
    np.testing.assert_allclose(project(theta, y, None), y)

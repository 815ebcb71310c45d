"""The baselines' RotorPy interface: SE3Control's keys and shapes, hover at hover, errors that
name the parameter, no mutable defaults (no simulation)."""

import inspect

import numpy as np
import pytest

from lagmpc_quadrotor.rotorpy import baselines as bl

pytest.importorskip("rotorpy")

from flight_helpers import hover_flat, hover_state, hummingbird

KEYS = {"cmd_motor_speeds": (4,), "cmd_motor_thrusts": (4,), "cmd_moment": (3,),
        "cmd_q": (4,), "cmd_w": (3,), "cmd_v": (3,), "cmd_acc": (3,)}
MAKERS = [bl.GeometricController, bl.GeometricIntegralController, bl.INDIController,
          bl.L1GeometricController]


@pytest.mark.parametrize("make", MAKERS)
def test_command_dict_matches_se3control_and_hovers_at_hover(make):
    qp = hummingbird()
    c = make(qp)
    for t in (0.0, 0.01, 0.02):
        out = c.update(t, hover_state(qp), hover_flat(t))
    assert isinstance(out["cmd_thrust"], float)
    for key, shape in KEYS.items():
        assert np.shape(out[key]) == shape, key
    assert out["cmd_thrust"] == pytest.approx(qp["mass"] * 9.81, rel=1e-6)
    np.testing.assert_allclose(out["cmd_motor_speeds"], hover_state(qp)["rotor_speeds"],
                               rtol=1e-6)
    np.testing.assert_allclose(out["cmd_q"], [0, 0, 0, 1], atol=1e-12)


def test_errors_name_the_parameter():
    qp = hummingbird()
    bad = dict(qp)
    del bad["k_eta"]
    with pytest.raises(ValueError, match="k_eta"):
        bl.GeometricController(bad)
    with pytest.raises(ValueError, match="kx"):
        bl.GeometricGains([1, 2], 1, 1, 1)
    with pytest.raises(ValueError, match="kv must be >= 0"):
        bl.GeometricGains(1, -1, 1, 1)
    with pytest.raises(TypeError, match="gains"):
        bl.GeometricController(qp, gains={"kx": 1})
    with pytest.raises(ValueError, match="bound_x"):
        bl.GeometricIntegralController(qp, bound_x=-1.0)
    with pytest.raises(ValueError, match="as_v"):
        bl.L1Params(1.0, -1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="wn"):
        bl.INDIController(qp, filter_wn=0.0)
    with pytest.raises(ValueError, match="mass"):
        bl.VehicleModel.from_quad_params({**qp, "mass": 0.0})
    state = hover_state(qp)
    del state["rotor_speeds"]
    with pytest.raises(ValueError, match="rotor_speeds"):
        bl.INDIController(qp).update(0.0, state, hover_flat(0.0))
    with pytest.raises(ValueError, match="x_dot"):
        bl.GeometricController(qp).update(0.0, hover_state(qp), {"x": np.zeros(3)})
    with pytest.raises(ValueError, match="q"):
        bl.GeometricController(qp).update(0.0, {**hover_state(qp), "q": np.zeros(4)},
                                          hover_flat(0.0))


def test_no_mutable_default_arguments():
    for obj in [*MAKERS, bl.GeometricGains, bl.L1Params, bl.SecondOrderLowPass]:
        for p in inspect.signature(obj).parameters.values():
            assert not isinstance(p.default, list | dict | set | np.ndarray), (obj, p.name)


def test_allocation_is_rotorpys():
    from rotorpy.controllers.quadrotor_control import SE3Control

    qp = hummingbird()
    np.testing.assert_allclose(bl.VehicleModel.from_quad_params(qp).f_to_TM,
                               SE3Control(qp).f_to_TM, atol=1e-15)


def test_filter_follows_a_ramp_with_its_exact_slope():
    f = bl.SecondOrderLowPass(50.0, 0.55)
    for k in range(200):
        y, yd = f.step(np.array([2.0 * 0.01 * k]), 0.01)
    np.testing.assert_allclose(yd, [2.0], rtol=1e-9)
    np.testing.assert_allclose(y, [2.0 * (1.99 - 2 * 0.55 / 50.0)], rtol=1e-9)

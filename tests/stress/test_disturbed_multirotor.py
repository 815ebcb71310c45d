"""RotorPy's Multirotor with disturbances: its derivative is RotorPy's own (oracle: RotorPy's
``_s_dot_fn``), the wrench and the rotor efficiency enter as stated, a step is RotorPy's step,
and the motor noise is reproducible from its generator."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.vehicles.multirotor import Multirotor

from lagmpc_quadrotor.rotorpy.disturbed import DisturbedMultirotor
from lagmpc_quadrotor.studies.stress.vehicle import benchmark_quad_params

REST = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.zeros(4)}


def _params():
    qp = benchmark_quad_params()
    qp.update(k_h=1e-3, k_flap=1e-4, c_Dx=0.01, c_Dy=0.02, c_Dz=0.03)  # every aero term on
    return qp


def _random_state(rng):
    s = rng.normal(size=20)
    s[16:] = rng.uniform(0.0, 900.0, 4)
    return s, rng.uniform(0.0, 1000.0, 4)


@pytest.mark.parametrize("aero", [True, False])
def test_derivative_is_rotorpys(aero):
    qp = _params()
    ref = Multirotor(qp, initial_state=REST, aero=aero)
    ours = DisturbedMultirotor(qp, initial_state=REST, aero=aero)
    rng = np.random.default_rng(0)
    for _ in range(50):
        s, cmd = _random_state(rng)
        a, b = ref._s_dot_fn(0.0, s, cmd), ours._s_dot_fn(0.0, s, cmd)
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def test_wrench_and_efficiency_enter_as_stated():
    qp = _params()
    veh = DisturbedMultirotor(qp, initial_state=REST, aero=True,
                              efficiency=[1.0, 0.5, 1.0, 1.0])
    base = DisturbedMultirotor(qp, initial_state=REST, aero=True)
    s, cmd = _random_state(np.random.default_rng(3))
    veh.external_force = np.array([1.0, -2.0, 0.5])
    veh.external_torque = np.array([0.01, 0.02, -0.03])
    # rotor 2 at half efficiency: half of its thrust and yaw torque gone; the wrench added
    d = veh._s_dot_fn(0.0, s, cmd) - base._s_dot_fn(0.0, s, cmd)
    x, y, z, w = s[6:10] / np.linalg.norm(s[6:10])
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    f2 = 0.5 * qp["k_eta"] * s[17] ** 2
    r2 = np.asarray(qp["rotor_pos"]["r2"])
    dM = -np.cross(r2, [0.0, 0.0, f2]) - np.array([0, 0, qp["rotor_directions"][1] * 0.5
                                                   * qp["k_m"] * s[17] ** 2])
    np.testing.assert_allclose(d[3:6], (veh.external_force - R @ [0, 0, f2]) / qp["mass"],
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d[10:13], veh.inv_inertia @ (veh.external_torque + dM),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(d[[0, 1, 2, 6, 7, 8, 9, 13, 14, 15, 16, 17, 18, 19]], 0.0)


def test_a_step_is_rotorpys_step():
    qp = _params()
    ref = Multirotor(qp, initial_state=REST, aero=True)
    ours = DisturbedMultirotor(qp, initial_state=REST, aero=True)
    state = {**REST, "rotor_speeds": np.full(4, 500.0), "wind": np.array([2.0, 0.0, 0.0])}
    ctrl = {"cmd_motor_speeds": np.array([600.0, 520.0, 480.0, 510.0])}
    a, b = ref.step(dict(state), ctrl, 0.01), ours.step(dict(state), ctrl, 0.01)
    for k in ("x", "v", "q", "w", "rotor_speeds"):
        np.testing.assert_allclose(b[k], a[k], rtol=1e-9, atol=1e-12)


def test_motor_noise_comes_from_its_generator():
    qp = benchmark_quad_params()
    ctrl = {"cmd_motor_speeds": np.full(4, 515.0)}
    s0 = {**REST, "rotor_speeds": np.full(4, 515.0)}
    out = []
    for _ in range(2):
        veh = DisturbedMultirotor(qp, initial_state=s0, motor_noise_std=50.0,
                                  rng=np.random.default_rng(9))
        out.append(veh.step(dict(s0), ctrl, 0.01)["rotor_speeds"])
    np.testing.assert_array_equal(out[0], out[1])
    assert np.std(out[0] - 515.0) > 5.0


def test_errors_name_the_parameter():
    qp = benchmark_quad_params()
    with pytest.raises(ValueError, match="efficiency"):
        DisturbedMultirotor(qp, initial_state=REST, efficiency=[1.0, 0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="efficiency"):
        DisturbedMultirotor(qp, initial_state=REST, efficiency=[1.0, 1.0])
    with pytest.raises(ValueError, match="motor_noise_std"):
        DisturbedMultirotor(qp, initial_state=REST, motor_noise_std=-1.0)
    with pytest.raises(TypeError, match="rng"):
        DisturbedMultirotor(qp, initial_state=REST, motor_noise_std=1.0)

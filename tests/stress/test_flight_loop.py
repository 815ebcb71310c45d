"""The flight loop: RotorPy's own loop is the oracle for an undisturbed flight; the delay line
applies each command ``d`` steps late (rotors at 0 before); the exits are RotorPy's safety
exits, a flip, a non-finite command and the caller's ``terminate``."""

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from flight_helpers import hover_flat, hover_state, hummingbird

from lagmpc_quadrotor.rotorpy.baselines import GeometricController
from lagmpc_quadrotor.rotorpy.disturbed import DisturbedMultirotor
from lagmpc_quadrotor.rotorpy.flight import FlightExit, fly, true_tilt_deg


class _Replay:
    """Commands rotor speeds from a table and records the states it is shown."""

    def __init__(self, speeds):
        self.speeds = speeds
        self.seen = []

    def update(self, t, state, flat):
        self.seen.append(np.array(state["rotor_speeds"]))
        return {"cmd_motor_speeds": self.speeds[len(self.seen) - 1]}


def test_undisturbed_flight_matches_rotorpys_environment():
    from rotorpy.environments import Environment
    from rotorpy.trajectories.hover_traj import HoverTraj
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    qp = hummingbird()
    s0 = hover_state(qp, q=(0.05, -0.03, 0.0, 1.0))
    env = Environment(vehicle=Multirotor(qp, initial_state=s0, aero=False),
                      controller=GeometricController(qp), trajectory=HoverTraj(), sim_rate=100,
                      world=World.empty((-9, 9, -9, 9, -9, 9)))
    ref = env.run(t_final=1.0, terminate=False, plot=False, animate_bool=False, verbose=False)
    rec = fly(DisturbedMultirotor(qp, initial_state=s0, aero=False), GeometricController(qp),
              hover_flat, initial_state=s0, duration=1.0)
    np.testing.assert_allclose(rec.x, ref["state"]["x"], atol=1e-9)
    np.testing.assert_allclose(rec.q, ref["state"]["q"], atol=1e-9)


def test_delay_line_applies_commands_late_and_starts_stopped():
    qp = hummingbird()
    s0 = hover_state(qp, rotor_speeds=np.zeros(4))
    speeds = np.outer(np.arange(1, 11) * 40.0, np.ones(4))
    ctrl = _Replay(speeds)
    veh = DisturbedMultirotor(qp, initial_state=s0, aero=False)
    rec = fly(veh, ctrl, hover_flat, initial_state=s0, duration=0.1, delay_steps=3)
    np.testing.assert_array_equal(rec.cmd_motor_speeds, speeds)
    # rotor speeds stay 0 until the first command arrives at step 3, then follow the lag
    assert np.all(rec.rotor_speeds[:4] == 0.0)
    assert np.all(rec.rotor_speeds[4] > 0.0)
    first = rec.rotor_speeds[4, 0]
    np.testing.assert_allclose(first, 40.0 * (1 - np.exp(-0.01 / qp["tau_m"])), rtol=1e-3)


def test_exits():
    qp = hummingbird()
    s0 = hover_state(qp)
    flip = {**s0, "q": np.array([1.0, 0.0, 0.0, 0.2])}  # upside down
    rec = fly(DisturbedMultirotor(qp, initial_state=flip, aero=False),
              _Replay(np.full((100, 4), 0.0)), hover_flat, initial_state=flip, duration=1.0)
    assert rec.exit is FlightExit.FLIPPED and rec.t[-1] == pytest.approx(0.01)
    spin = {**s0, "w": np.array([0.0, 0.0, 150.0])}
    rec = fly(DisturbedMultirotor(qp, initial_state=spin, aero=False),
              _Replay(np.full((100, 4), 500.0)), hover_flat, initial_state=spin, duration=1.0)
    assert rec.exit is FlightExit.OVER_SPIN
    nan = np.full((100, 4), np.nan)
    rec = fly(DisturbedMultirotor(qp, initial_state=s0, aero=False), _Replay(nan), hover_flat,
              initial_state=s0, duration=1.0)
    assert rec.exit is FlightExit.NON_FINITE and not rec.completed
    rec = fly(DisturbedMultirotor(qp, initial_state=s0, aero=False),
              GeometricController(qp), hover_flat, initial_state=s0, duration=1.0,
              terminate=lambda t, s, f: "late" if t >= 0.5 else None)
    assert rec.exit is FlightExit.TERMINATED and rec.message == "late at t = 0.5 s"
    assert rec.t[-1] == pytest.approx(0.5) and rec.x.shape == (51, 3)


def test_tilt_is_the_body_z_angle():
    q = np.array([[0, 0, 0, 1.0], [np.sin(0.25), 0, 0, np.cos(0.25)],
                  [0, np.sin(1.0), 0, np.cos(1.0)]])
    np.testing.assert_allclose(true_tilt_deg(q), [0.0, np.rad2deg(0.5), np.rad2deg(2.0)],
                               atol=1e-9)


def test_errors_name_the_parameter():
    qp = hummingbird()
    s0 = hover_state(qp)
    veh = DisturbedMultirotor(qp, initial_state=s0)
    c = GeometricController(qp)
    with pytest.raises(ValueError, match="duration"):
        fly(veh, c, hover_flat, initial_state=s0, duration=0.0)
    with pytest.raises(ValueError, match="delay_steps"):
        fly(veh, c, hover_flat, initial_state=s0, duration=1.0, delay_steps=-1)
    ctbm = DisturbedMultirotor(qp, initial_state=s0, control_abstraction="cmd_ctbm")
    with pytest.raises(ValueError, match="control_abstraction"):
        fly(ctbm, c, hover_flat, initial_state=s0, duration=1.0)

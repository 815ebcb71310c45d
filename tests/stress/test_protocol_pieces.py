"""The stress protocol's pieces: pulse timing, pulses, the gusty wind, the references (oracle:
finite differences and their closed forms) and the seeded trial set-up."""

import itertools
import math

import numpy as np
import pytest

from lagmpc_quadrotor.studies.stress.disturbances import (
    GUST_RATIO,
    GustyWind,
    Pulses,
    horizontal_direction,
    sphere_direction,
    toggle_times,
)
from lagmpc_quadrotor.studies.stress.protocol import (
    DEFAULT_TILT_DEG,
    FULL,
    QUICK,
    SIM_DT,
    stream,
    trial_setup,
)
from lagmpc_quadrotor.studies.stress.references import (
    BenchmarkCircle,
    Hover,
    MinimumJerk,
    RampedCurve,
)


def test_toggle_times_follow_the_benchmarks_rule():
    counts = set()
    for seed in range(300):
        t = toggle_times(np.random.default_rng(seed))
        counts.add(len(t))
        assert all(0.5 <= x <= 4.5 for x in t)
        assert all(b - a >= 0.5 for a, b in itertools.pairwise(t))
    assert counts == {1, 2, 3, 4}


def test_pulses_start_off_and_flip_at_each_toggle():
    p = Pulses([1.0, 2.0, 3.0], (1.0, 2.5))
    assert not p.is_on(0.99) and p.is_on(1.0) and p.is_on(2.4) and not p.is_on(2.5)
    np.testing.assert_array_equal(p(1.5), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(p(3.0), [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="toggles"):
        Pulses([1.0, 0, 0], (2.0, 1.0))
    with pytest.raises(ValueError, match="vector"):
        Pulses([1.0, 0], (1.0,))


def test_directions_are_unit_vectors():
    rng = np.random.default_rng(0)
    d = np.array([sphere_direction(rng) for _ in range(2000)])
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.all(np.abs(d.mean(axis=0)) < 0.06)  # uniform: no preferred direction
    h = horizontal_direction(rng)
    assert h[2] == 0.0 and math.isclose(np.linalg.norm(h), 1.0)


def test_gusty_wind_has_the_stated_mean_and_intensities():
    d = np.array([0.6, 0.8, 0.0])
    w = GustyWind(10.0, d, dt=SIM_DT, seed=4)
    v = np.array([w(k * SIM_DT) for k in range(60_000)])  # 600 s
    np.testing.assert_allclose(v.mean(axis=0), 10.0 * d, atol=0.6)
    g = v - 10.0 * d
    along, across = g @ d, g @ np.array([-0.8, 0.6, 0.0])
    for got, want in ((along, GUST_RATIO[0]), (across, GUST_RATIO[1]), (g[:, 2], GUST_RATIO[2])):
        assert abs(np.std(got) / (10.0 * want) - 1.0) < 0.25
    np.testing.assert_array_equal(w(1.234), GustyWind(10.0, d, dt=SIM_DT, seed=4)(1.234))
    np.testing.assert_array_equal(GustyWind(0.0, d, dt=SIM_DT, seed=4)(3.0), np.zeros(3))
    with pytest.raises(ValueError, match="direction"):
        GustyWind(1.0, [1.0, 0.0, 0.1], dt=SIM_DT, seed=0)


@pytest.mark.parametrize("ref", [
    BenchmarkCircle(), MinimumJerk((1.0, -2.0, 0.5), (0.5, 1.0, -1.0), (1.0, 0.0, 2.0), 5.0),
    RampedCurve("circle", 3.0, 5.0, 2.5), RampedCurve("lemniscate", 3.0, 6.0, 3.0)])
def test_reference_derivatives_are_consistent(ref):
    t = np.linspace(0.05, 6.5, 400)
    h = 1e-5
    d, dp, dm = ref.derivatives(t), ref.derivatives(t + h), ref.derivatives(t - h)
    for k in range(4):
        np.testing.assert_allclose((dp[k] - dm[k]) / (2 * h), d[k + 1], rtol=1e-5,
                                   atol=1e-4 * (1 + np.abs(d[k + 1]).max()))


def test_references_start_as_the_benchmark():
    c = BenchmarkCircle()
    f = c.flat_output(0.0)
    np.testing.assert_allclose(f["x"], 0.0, atol=1e-15)
    np.testing.assert_allclose(f["x_dot"], [0.0, 2 * np.pi * 0.2 * 2.0, 0.0], atol=1e-12)
    assert c.speed == pytest.approx(2.513, abs=1e-3)
    m = MinimumJerk((1.0, -2.0, 0.5), (0.5, 1.0, -1.0), (1.0, 0.0, 2.0), 5.0)
    d0, d5 = m.derivatives(np.array([0.0]))[:, 0], m.derivatives(np.array([5.0]))[:, 0]
    np.testing.assert_allclose(d0[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(d5[:3], [[1.0, -2.0, 0.5], [0.5, 1.0, -1.0], [1.0, 0.0, 2.0]],
                               atol=1e-9)
    for shape in ("circle", "lemniscate"):
        r = RampedCurve(shape, 3.0, 4.0, 2.0)
        d = r.derivatives(np.array([0.0, 10.0]))
        np.testing.assert_allclose(d[:2, 0], 0.0, atol=1e-12)  # from rest at the origin
        speeds = np.linalg.norm(r.derivatives(np.linspace(2.0, 2.0 + r.lap_time, 2000))[1],
                                axis=1)
        assert speeds.max() == pytest.approx(4.0, rel=1e-3)  # the peak speed after the ramp
    np.testing.assert_array_equal(Hover().derivatives(np.zeros(3)), np.zeros((5, 3, 3)))


def test_ned_view_is_rotorpys_world_rotated_about_x():
    c = BenchmarkCircle()
    s = c.sample(np.array([0.7]))
    d = c.derivatives(np.array([0.7]))
    np.testing.assert_allclose(s.position[0], d[0, 0] * [1, -1, -1])
    np.testing.assert_allclose(s.velocity[0], d[1, 0] * [1, -1, -1])


def _cfg(**kw):
    return {"experiment": "nominal", "intensity": 0.0, "trajectory": "random",
            "controller": "se3", "seed": 11, **kw}


def test_a_seed_draws_the_same_trial_for_every_controller_and_experiment():
    a = trial_setup(_cfg())
    b = trial_setup(_cfg(controller="robust-preview", experiment="wind", intensity=6.0))
    assert a.reference == b.reference  # the random reference is common
    assert a.reference != trial_setup(_cfg(seed=12)).reference
    np.testing.assert_array_equal(a.motor_rng.normal(size=4), b.motor_rng.normal(size=4))
    w1 = trial_setup(_cfg(experiment="wind", intensity=6.0)).wind
    w2 = trial_setup(_cfg(experiment="wind", intensity=6.0, controller="indi")).wind
    np.testing.assert_array_equal(w1(2.0), w2(2.0))


def test_each_experiment_sets_its_one_disturbance():
    s = trial_setup(_cfg(experiment="mass", intensity=2.0))
    assert s.quad_params["mass"] == pytest.approx(2 * 0.826)
    s = trial_setup(_cfg(experiment="inertia", intensity=0.5))
    assert s.quad_params["Izz"] == pytest.approx(0.5 * 0.0074)
    s = trial_setup(_cfg(experiment="rotor", intensity=0.6))
    assert sorted(s.efficiency.tolist()) == pytest.approx([0.4, 1.0, 1.0, 1.0])
    s = trial_setup(_cfg(experiment="force", intensity=3.0))
    assert s.torque is None and np.linalg.norm(s.force.vector) == pytest.approx(3.0)
    s = trial_setup(_cfg(experiment="torque", intensity=0.1))
    assert s.force is None and np.linalg.norm(s.torque.vector) == pytest.approx(0.1)
    assert trial_setup(_cfg(experiment="delay", intensity=40.0)).delay_steps == 4
    assert trial_setup(_cfg(experiment="tilt", intensity=45.0, trajectory="circle")
                       ).tilt_deg == 45.0
    s = trial_setup(_cfg(experiment="speed", intensity=4.0, trajectory="lemniscate"))
    assert isinstance(s.reference, RampedCurve) and s.steady_from == 2.0
    assert s.duration == pytest.approx(SIM_DT * math.ceil((2.0 + s.reference.lap_time)
                                                          / SIM_DT - 1e-9))
    n = trial_setup(_cfg())
    assert (n.wind, n.force, n.torque, n.delay_steps, n.tilt_deg) == (
        None, None, None, 0, DEFAULT_TILT_DEG)
    assert n.quad_params["mass"] == 0.826 and np.all(n.efficiency == 1.0)


def test_bad_trial_configurations_are_named():
    with pytest.raises(ValueError, match="missing"):
        trial_setup({"experiment": "wind"})
    with pytest.raises(ValueError, match="experiment"):
        trial_setup(_cfg(experiment="storm"))
    with pytest.raises(ValueError, match="trajectory"):
        trial_setup(_cfg(trajectory="spiral"))
    with pytest.raises(ValueError, match="multiple of 10 ms"):
        trial_setup(_cfg(experiment="delay", intensity=15.0))
    with pytest.raises(ValueError, match="rotor efficiency loss"):
        trial_setup(_cfg(experiment="rotor", intensity=1.0))
    with pytest.raises(ValueError, match="name"):
        stream(1, "gusts")


def test_grids_hold_their_nominal_points_and_the_issues_ranges():
    for g in (FULL, QUICK):
        for e in g.experiments:
            assert list(e.intensities) == sorted(e.intensities)
            if e.nominal is not None:
                assert e.nominal in e.intensities
    f = {e.name: e for e in FULL.experiments}
    assert f["wind"].intensities[-1] >= 12.0
    assert f["mass"].intensities[0] <= 0.5 and f["mass"].intensities[-1] >= 2.0
    assert f["inertia"].intensities[0] <= 0.5 and f["inertia"].intensities[-1] >= 2.0
    assert f["rotor"].intensities[-1] == pytest.approx(0.6)  # one rotor down to 40 %
    assert f["speed"].intensities[0] == 1.0 and f["speed"].intensities[-1] == 8.0

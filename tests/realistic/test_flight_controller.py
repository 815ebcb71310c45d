"""The realistic scenarios' whole flight controller: built from a scenario, generated as C,
and flown; the mixer as an output map."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from lagmpc.codegen import find_compiler
from lagmpc_quadrotor import QuadrotorParams, rotor_speeds
from lagmpc_quadrotor.cli import main
from lagmpc_quadrotor.scenarios import build, load_scenario, run
from lagmpc_quadrotor.scenarios.build import flight_controller
from lagmpc_quadrotor.vehicle.commands import rotor_speed_map

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


def test_rotor_speed_map_is_the_mixer():
    p = QuadrotorParams(frame="x")
    om = rotor_speed_map(p)
    for u in ([0.0, 0.0, 0.0, 0.0], [2.0, 0.1, -0.2, 0.01], [-30.0, 0.0, 0.0, 0.0],
              [40.0, 1.0, 1.0, 0.1]):
        np.testing.assert_allclose(om.apply(u), rotor_speeds(u, p), rtol=1e-12)


def test_flight_controller_of_a_scenario_is_its_provider_and_controller():
    cfg = load_scenario("realistic-circle", settings=("duration=2.0",))
    f = flight_controller(cfg, mixer=True)
    ctrl = build(cfg)[0]
    prov = ctrl.provider
    assert f.assembly.layout == prov.layout and f.assembly.lag_source == "telemetry"
    np.testing.assert_array_equal(f.assembly.observer.L, prov.observer.L)
    assert f.output_map is not None and f.output_map.n_outputs == 4
    with pytest.raises(ValueError, match="has no online QP"):
        flight_controller(load_scenario("paper-circle", settings=("controller.kind='lqr'",)))


@needs_cc
def test_codegen_writes_the_whole_realistic_flight_controller(tmp_path, capsys):
    assert main(["codegen", "realistic-circle", "--out", str(tmp_path), "--precision",
                 "single", "--mixer"]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"lagmpc_control.h", "lagmpc_control.c", "lagmpc_control_data.c"} <= names
    assert "lagmpc_control(" in (tmp_path / "lagmpc_control.h").read_text()
    assert main(["codegen", "paper-circle", "--out", str(tmp_path / "p"), "--mixer"]) == 2
    assert "--mixer needs a whole flight controller" in capsys.readouterr().err


@needs_cc
def test_realistic_flight_controller_in_c_equals_python(tmp_path):
    from lagmpc.codegen import CFlightController

    cfg = load_scenario("realistic-circle", settings=("duration=4.0",))
    ctrl, plant, traj, _ = build(cfg)
    prov = ctrl.provider
    py = flight_controller(cfg)
    c = CFlightController(flight_controller(cfg), cache_dir=tmp_path)
    prov.reset()
    py.reset()
    x = plant.state
    ref = traj.outputs(np.arange(200) * 0.02)
    worst = 0.0
    for k in range(200):
        y, tel = prov.measure(x)
        a = py.control(y, tel, ref[k]).result.u
        b = c.control(copy.copy(y), tel, ref[k])[0].u
        worst = max(worst, float(np.abs(a - b).max()))
        x = plant.step(a)
    assert worst <= 1e-9


@needs_cc
@pytest.mark.slow
def test_c_backend_flies_the_realistic_scenario_as_the_reference():
    a = run(load_scenario("realistic-circle", settings=("duration=20.0",)))
    b = run(load_scenario("realistic-circle", settings=("duration=20.0",
                                                        "controller.backend='c'")))
    assert a.result.success and b.result.success
    np.testing.assert_allclose(b.result.states, a.result.states, rtol=0, atol=1e-7)

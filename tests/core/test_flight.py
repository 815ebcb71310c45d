"""The whole flight controller: state assembly, MPC step and output map, in Python and in C.

Oracles: the assembly is checked against the state built by hand (``ActuatorLayout.state``,
a ``KalmanFilter`` updated by hand); the generated ``<prefix>_control`` against the Python
``FlightController`` on a closed loop (double precision: the same arithmetic up to rounding,
so 1e-9 on ``u``); the C struct's offsets against the C compiler's ``offsetof``.
"""

from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest

from lagmpc import DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.actuators import actuator_layout, with_actuators
from lagmpc.codegen import find_compiler, generate_flight
from lagmpc.codegen._render import workspace_ctypes
from lagmpc.codegen.flight import flight_extents
from lagmpc.control import FlightController, OutputMap
from lagmpc.control.step_spec import C_CONTROLLER
from lagmpc.estimation import KalmanFilter, StateAssembly, with_disturbances

U_TOL = 1e-9
AC = np.array([[0.0, 1.0], [0.0, -22.5]])  # the DC servo of the guide: angle, speed
BC = np.array([[0.0], [25.0]])
SERVO = DiscreteModel.from_continuous(AC, BC, [[1.0, 0.0]], dt=0.01)


def _design(observer: bool, lag_source: str = "telemetry", output: bool = False):
    lagged = with_actuators(SERVO, 0.03, 1, continuous=(AC, BC))
    layout = actuator_layout(SERVO, 0.03, 1)
    mpc = LaguerreMPC(lagged, a=0.8, N=5, Np=50, R=0.02, constraint_instants=8,
                      input_bounds=InputBounds(u_min=-12, u_max=12, du_min=-1.5, du_max=1.5),
                      state_bounds=[StateBound(G=np.eye(1, lagged.n_states, 1), lower=-8.0,
                                               upper=8.0, instants=range(1, 9))])
    kf = None
    if observer:
        md, H = with_disturbances(lagged, input_disturbances=[0], H=np.eye(2, lagged.n_states))
        kf = KalmanFilter(md, np.diag([1e-8, 1e-4, 1e-4, 1e-12, 1e-3]),
                          np.diag([4e-6, 1e-2]), H=H)
    om = (OutputMap(matrix=[[0.5]], offset=[6.0], lower=[0.0], upper=[9.0], sqrt=True)
          if output else None)
    return FlightController(mpc, layout, observer=kf, lag_source=lag_source, output_map=om)


def _loop(flight, other=None, steps=120, seed=0):
    """Drive the lagged, delayed servo with ``flight``; ``other`` gets the same inputs and its
    u is compared each step. Returns the largest difference."""
    plant = with_actuators(SERVO, 0.03, 1, continuous=(AC, BC))
    rng = np.random.default_rng(seed)
    x = np.zeros(plant.n_states)
    worst = 0.0
    for k in range(steps):
        y = x[:2] + 1e-3 * rng.standard_normal(2)
        if flight.assembly.observer is None:
            y = x[:2]
        tel = x[2:3]
        r = np.array([1.0 if k < 60 else -0.5])
        out = flight.control(y, tel, r)
        if other is not None:
            res_o = other.control(y, tel, r)
            worst = max(worst, float(np.abs(out.result.u - res_o[0].u).max()))
        x = plant.A @ x + plant.B @ out.result.u + 0.01 * np.array([0.0, 1.0, 0.0, 0.0])
    return worst


def test_assembly_without_a_filter_is_the_layout_state():
    layout = actuator_layout(SERVO, [0.03], 2)
    a = StateAssembly(layout)
    past = [np.zeros(1), np.zeros(1)]
    for k in range(4):
        x, tel = np.array([k, -k]), np.array([0.1 * k])
        got = a.state(x, tel)
        want = layout.state(x, tel, np.array(past))
        np.testing.assert_array_equal(got, want)
        u = np.array([k + 1.0])
        a.record(u)
        past = [u, past[0]]


def test_assembly_with_a_filter_updates_it_with_the_last_command():
    f = _design(observer=True, lag_source="estimate")
    kf = f.assembly.observer
    ref = KalmanFilter(kf.model, kf.W, kf.V, H=kf.H)
    a = StateAssembly(f.assembly.layout, observer=kf, lag_source="estimate")
    u_last = np.zeros(1)
    past = np.zeros(1)
    for k in range(5):
        y = np.array([0.1 * k, -0.2])
        got = a.state(y)
        xh = ref.update(y, u_last)
        want = xh[:4].copy()
        want[3] = past[0]  # the delay line: the known command, not the estimate
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
        u_last = np.array([0.3 * k])
        past = u_last.copy()
        a.record(u_last)


def test_assembly_and_controller_refuse_bad_arguments():
    layout = actuator_layout(SERVO, 0.03, 1)
    with pytest.raises(ValueError, match="lag_source = 'estimate' needs an observer"):
        StateAssembly(layout, lag_source="estimate")
    with pytest.raises(ValueError, match="lag_source must be one of"):
        StateAssembly(layout, lag_source="rotors")
    with pytest.raises(ValueError, match="telemetry is needed"):
        StateAssembly(layout).state(np.zeros(2))
    mpc = LaguerreMPC(SERVO, a=0.8, N=4, Np=30)
    with pytest.raises(ValueError, match="layout has 4 states"):
        FlightController(mpc, layout)
    with pytest.raises(ValueError, match="lower must be >= 0 with sqrt"):
        OutputMap(matrix=[[1.0]], offset=[0.0], lower=[-1.0], upper=[1.0], sqrt=True)


def test_flight_controller_is_assembly_then_step_then_output_map():
    f = _design(observer=True, output=True)
    twin = _design(observer=True, output=True)
    for k in range(6):
        y, tel, r = np.array([0.01 * k, 0.0]), np.array([0.2]), np.array([1.0])
        out = f.control(y, tel, r)
        xc = twin.assembly.state(y, tel)
        res = twin.controller.step(xc, r)
        twin.assembly.record(res.u)
        np.testing.assert_array_equal(out.state, xc)
        np.testing.assert_array_equal(out.result.u, res.u)
        np.testing.assert_allclose(out.commands, np.sqrt(np.clip(0.5 * res.u + 6.0, 0, 9)))


needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")


@needs_cc
@pytest.mark.parametrize(("observer", "lag_source", "output"),
                         [(False, "telemetry", False), (True, "estimate", True),
                          (True, "telemetry", False)])
def test_generated_control_equals_the_python_flight_controller(tmp_path, observer, lag_source,
                                                               output):
    from lagmpc.codegen.flight_binding import CFlightController

    py = _design(observer, lag_source, output)
    c = CFlightController(_design(observer, lag_source, output), cache_dir=tmp_path)
    assert _loop(py, c) <= U_TOL


@needs_cc
def test_generated_control_in_single_precision_stays_close(tmp_path):
    from lagmpc.codegen.flight_binding import CFlightController

    py = _design(True, "telemetry", True)
    c = CFlightController(_design(True, "telemetry", True), cache_dir=tmp_path,
                          precision="single", store_gram=True)
    assert _loop(py, c, steps=60) <= 1e-3  # volts, on commands of up to 12 V


def test_a_time_varying_filter_cannot_be_generated(tmp_path):
    f = _design(True)
    kf = f.assembly.observer
    tv = KalmanFilter(kf.model, kf.W, kf.V, H=kf.H, steady_state=False)
    flight = FlightController(f.controller, f.assembly.layout, observer=tv)
    with pytest.raises(ValueError, match="time-varying"):
        generate_flight(flight, tmp_path)
    with pytest.raises(TypeError, match="must be a FlightController"):
        generate_flight(f.controller, tmp_path)


@needs_cc
def test_controller_struct_offsets_equal_the_specification(tmp_path):
    f = _design(True, "telemetry", True)
    code = generate_flight(f, tmp_path / "gen", prefix="fc")
    members = [m.name for m in C_CONTROLLER]
    src = ["#include <stdio.h>", "#include <stddef.h>", '#include "fc_control.h"',
           "int main(void) {"]
    src += [f'    printf("{m} %ld\\n", (long)offsetof(fc_controller, {m}));' for m in members]
    src += ['    printf("size %ld\\n", (long)sizeof(fc_controller));',
            '    printf("call %ld\\n", (long)fc_controller_size());', "    return 0;", "}"]
    (tmp_path / "probe.c").write_text("\n".join(src) + "\n")
    exe = tmp_path / "probe"
    subprocess.run([find_compiler(), "-std=c99", "-I", str(code.out_dir),
                    str(tmp_path / "probe.c"), *map(str, code.sources), "-lm", "-o", str(exe)],
                   check=True)
    got = dict(line.split() for line in subprocess.run(
        [str(exe)], check=True, capture_output=True, text=True).stdout.splitlines())
    tail = workspace_ctypes(flight_extents(f), ctypes.c_double, conditions={},
                            members=C_CONTROLLER)
    from lagmpc.codegen.generator import design_extents, workspace_conditions

    ws = workspace_ctypes(design_extents(f.controller.qp, True), ctypes.c_double,
                          conditions=workspace_conditions(f.controller.qp, True))
    whole = type("W", (ctypes.Structure,), {"_fields_": [("step", ws), *tail._fields_]})
    for m in members:
        assert int(got[m]) == getattr(whole, m).offset, m
    assert int(got["size"]) == int(got["call"]) == ctypes.sizeof(whole)

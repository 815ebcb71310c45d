"""Processor-in-the-loop of the whole flight controller (filter, state assembly, step and
mixer as one ``<prefix>_control`` call on the emulated Cortex-M4F) against the same C on
the host (oracle: :class:`lagmpc.codegen.CFlightController`, single precision, x86-64 gcc;
no FMA contraction under ``-std=c99``, so they agree bit for bit)."""

import copy

import numpy as np
import pytest
from embedded_helpers import needs_emulator

from lagmpc.codegen import CFlightController, PILFlightController
from lagmpc_quadrotor.scenarios import build, load_scenario
from lagmpc_quadrotor.scenarios.build import flight_controller

pytestmark = needs_emulator


@pytest.fixture(scope="module")
def realistic(cache):
    cfg = load_scenario("realistic-circle", settings=("duration=2.0",))
    pil = PILFlightController(flight_controller(cfg, mixer=True), cache_dir=cache)
    return cfg, pil


def test_pil_flight_controller_equals_host_single_precision_bit_for_bit(realistic, cache):
    cfg, pil = realistic
    ctrl, plant, traj, _ = build(cfg)
    prov = ctrl.provider
    host = CFlightController(flight_controller(cfg, mixer=True), precision="single",
                             cache_dir=cache)
    pil.reset()
    pil.clear_counts()
    prov.reset()
    x = plant.state
    ref = traj.outputs(np.arange(25) * 0.02)
    for k in range(25):
        y, tel = prov.measure(x)
        (a, va), (b, vb) = (pil.control(copy.copy(y), tel, ref[k]),
                            host.control(copy.copy(y), tel, ref[k]))
        assert np.array_equal(a.u, b.u) and np.array_equal(a.du, b.du), k
        assert np.array_equal(a.eta, b.eta) and np.array_equal(a.slack, b.slack), k
        assert np.array_equal(va, vb), k
        assert (a.status, a.fallback, a.iterations, a.n_active) == (
            b.status, b.fallback, b.iterations, b.n_active), k
        x = plant.step(a.u)
    assert np.array_equal(pil.u_prev, a.u)
    n = pil.instruction_counts
    assert n.size == 25 and n.min() > 10_000  # the filter, assembly and step all ran
    assert len(pil.cycle_estimates) == 25
    assert 64 < pil.stack_bytes < 16384


def test_flight_firmware_holds_one_step_workspace(realistic):
    """The firmware's step entry (main's replay path) runs on the controller's own step
    workspace: RAM holds the step's workspace once (it once held a second copy beside the
    controller's, 42 KB more on this design)."""
    import ctypes

    from lagmpc.codegen._render import workspace_ctypes
    from lagmpc.codegen.embedded.elf import read_elf
    from lagmpc.codegen.generator import design_extents, workspace_conditions

    _, pil = realistic
    syms = read_elf(pil.firmware.elf).symbols
    assert "pil_c" in syms and "pil_ws" not in syms
    gram = False  # the PIL flight controller's default: the Gram matrix not stored
    ws = ctypes.sizeof(workspace_ctypes(design_extents(pil.qp, gram), ctypes.c_float,
                                        conditions=workspace_conditions(pil.qp, gram)))
    assert ws <= pil.firmware.sizes.bss < 2 * ws


def test_pil_flight_controller_validation(realistic):
    cfg, pil = realistic
    with pytest.raises(TypeError, match="Parameter flight must be a FlightController"):
        PILFlightController(object())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="Parameter target"):
        PILFlightController(flight_controller(cfg), target="host")
    pil.reset()
    before = pil.u_prev
    with pytest.raises(ValueError, match="Parameter y"):
        pil.control(np.full(pil.flight.assembly.n_measurements, np.nan), None, np.zeros(3))
    assert np.array_equal(pil.u_prev, before)

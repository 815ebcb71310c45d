"""Processor-in-the-loop: the generated step on the emulated Cortex-M4F against the same C
on the host (oracle: :class:`lagmpc.codegen.CController`, single precision, which runs the
same source compiled by x86-64 gcc; with ``-std=c99`` neither compiler contracts into FMA, so
the results agree bit for bit), and against QEMU booting the same firmware."""

import json

import numpy as np
import pytest
from embedded_helpers import TIGHT, needs_emulator

from lagmpc.codegen import CController, PILController
from lagmpc.codegen.embedded.pil import example_loop
from lagmpc.control.types import ControllerState
from lagmpc_quadrotor.cli import main
from lagmpc_quadrotor.scenarios import load_scenario, run

pytestmark = needs_emulator


@pytest.fixture(scope="module")
def pil(tight, cache):
    return PILController(tight[1], cache_dir=cache)


def test_pil_step_equals_host_single_precision_step_bit_for_bit(tight, cache, pil):
    _, mpc, X, R = tight
    host = CController(mpc, precision="single", cache_dir=cache)
    pil.reset()
    host.reset()
    pil.clear_counts()
    active = 0
    for k in range(X.shape[0]):
        a, b = pil.step(X[k], R[k]), host.step(X[k], R[k])
        assert np.array_equal(a.u, b.u) and np.array_equal(a.du, b.du), k
        assert np.array_equal(a.eta, b.eta) and np.array_equal(a.slack, b.slack), k
        assert (a.status, a.fallback, a.iterations, a.n_active) == (
            b.status, b.fallback, b.iterations, b.n_active), k
        active += a.n_active > 0
    assert active > X.shape[0] // 4  # the sequence exercises the active set
    sa, sb = pil.get_state(), host.get_state()
    assert np.array_equal(sa.u_prev, sb.u_prev) and np.array_equal(sa.x_prev, sb.x_prev)
    assert np.array_equal(sa.multipliers, sb.multipliers)
    n = pil.instruction_counts
    assert n.size == X.shape[0] and n.min() > 1000
    assert len(pil.cycle_estimates) == n.size
    assert all(e.instructions == c for e, c in zip(pil.cycle_estimates, n, strict=True))
    assert 1.0 < np.median([e.cycles / e.instructions for e in pil.cycle_estimates]) < 3.0
    assert 64 < pil.stack_bytes < 4096


def test_state_round_trip_and_validation(tight, pil):
    _, mpc, X, R = tight
    pil.reset()
    for k in range(5):
        pil.step_u(X[k], R[k])
    saved = pil.get_state()
    u5 = pil.step(X[5], R[5]).u
    pil.set_state(saved)
    # the memory restored is the step's (u_prev, x_prev, multipliers), not Goldfarb-Idnani's
    # factor kept between steps: the step starts cold from the multipliers and solves the
    # same QP, to float rounding on this binding design
    u5r = pil.step(X[5], R[5]).u
    assert np.allclose(u5r, u5, rtol=0, atol=1e-4)
    pil.set_state(saved)
    assert np.array_equal(pil.step(X[5], R[5]).u, u5r)
    pil.reset(u_prev=np.full(4, 0.1))
    assert np.allclose(pil.u_prev, 0.1, atol=1e-7)
    assert pil.get_state().x_prev is None
    with pytest.raises(ValueError, match="u_prev"):
        pil.reset(u_prev=np.full(4, 1e6))
    with pytest.raises(ValueError, match="Parameter x contains NaN"):
        pil.step(np.full(12, np.nan), R[0])
    with pytest.raises(TypeError, match=r"multipliers|ControllerState"):
        pil.set_state(ControllerState(np.zeros(4), None, "no"))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="Parameter mpc must be a LaguerreMPC"):
        PILController(object())
    with pytest.raises(ValueError, match="Parameter target"):
        PILController(mpc, target="host")
    with pytest.raises(ValueError, match="Parameter precision"):
        PILController(mpc, precision="half")
    pil.reset()


def test_short_closed_loop_on_the_nonlinear_plant(tight, cache):
    cfg = load_scenario("fast-circle", settings=[*TIGHT, "duration=3.0",
                                                 "controller.backend='pil'"])
    r = run(cfg).result  # the scenario backend: PILController(mpc), single precision
    assert r.success and r.inputs.shape[0] == 30
    # the PIL reports the estimated on-chip time (cycles at 168 MHz) as the solve time
    assert np.all(r.solve_time > 1e-6) and np.all(r.solve_time < 1.0)
    host = run(cfg, controller=CController(tight[1], precision="single", cache_dir=cache))
    assert np.array_equal(r.inputs, host.result.inputs)
    assert np.array_equal(r.states, host.result.states)


def test_qemu_boots_the_same_firmware_and_agrees(tight, pil):
    from lagmpc.codegen.embedded.qemu import find_qemu, run_qemu

    if find_qemu() is None:
        pytest.skip("no qemu-system-arm: apt-get install qemu-system-arm")
    _, _, X, R = tight
    pil.reset()
    pil.clear_counts()
    U = np.array([pil.step_u(X[k], R[k]) for k in range(X.shape[0])])
    q = run_qemu(pil.firmware.elf, X, R, n_u=4)
    assert np.array_equal(q.u, U)  # real boot (CPACR, .data/.bss), same arithmetic
    assert np.all(q.codes == 0)
    assert q.instructions is not None
    gap = q.instructions - pil.instruction_counts
    # the markers' bodies and the calls between them: one constant for every step
    assert np.unique(gap).size == 1 and 0 < gap[0] < 16
    assert q.stack_bytes >= pil.stack_bytes


def test_example_loop_and_cli_target_build(tmp_path, capsys):
    assert main(["codegen", "fast-circle", "--out", str(tmp_path / "g"), "--precision",
                 "single", "--target", "cortex-m4f"]) == 0
    out = capsys.readouterr().out
    assert "flash (text + data)" in out and "stack high-water mark" in out
    assert (tmp_path / "g" / "lagmpc_cortex-m4f.elf").is_file()
    with pytest.raises(ValueError, match="Parameter steps"):
        example_loop(None, 0)


def test_pil_study_writes_its_results(tmp_path, capsys):
    out = tmp_path / "pil"
    assert main(["pil", "fast-circle", "--set", "duration=2.0", "--out", str(out),
                 "--no-figures", "-q"]) == 0
    (d,) = json.loads((out / "pil.json").read_text())["flights"]
    assert d["equal_to_host"] is True and d["max_state_gap"] == 0.0
    assert d["suboptimal_steps"] == 0 and d["inputs_within_bounds"]
    assert d["steps"] == len(d["counts"]) == 20
    assert d["instructions"]["max"] >= d["instructions"]["p99"] >= d["instructions"]["median"]
    text = (out / "pil.md").read_text()
    assert "bit for bit" in text and "ESTIMATE" in text and "fits" in text
    head = (out / "headline.md").read_text()
    assert "| `fast-circle` | step | 20 | completes" in head

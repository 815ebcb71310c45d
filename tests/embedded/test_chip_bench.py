"""The chip benchmark's recording and table (the emulator runs are the study's; DAQP's
sources are downloaded only when it runs)."""

import numpy as np
import pytest

from lagmpc_quadrotor.scenarios import load_scenario, run
from lagmpc_quadrotor.scenarios.build import design_controller, design_model
from lagmpc_quadrotor.studies.bench import load_benchmark


def test_recorded_inner_states_replay_the_closed_loop():
    """Oracle: a fresh reference MPC fed the recorded states and references gives the inputs
    the recorded closed loop applied (so the recording is what the inner step saw)."""
    cb = load_benchmark("codegen_bench")
    if cb is None:
        pytest.skip("needs the source checkout's benchmarks/")
    cfg = load_scenario("realistic-circle", settings=("duration=0.6",))
    rec = cb.record_case(cfg)
    c = {**cfg["controller"], "backend": "reference"}
    mpc = design_controller({**cfg, "controller": c}, design_model(cfg)[0])
    assert rec["X"].shape == (30, mpc.plant.n_states) and rec["R"].shape[0] == 30
    U = np.array([mpc.step(x, r).u for x, r in zip(rec["X"], rec["R"], strict=True)])
    np.testing.assert_array_equal(U, run({**cfg, "controller": c}).result.inputs)
    np.testing.assert_array_equal(rec["Up"][1:], U[:-1])


def test_headline_rows_and_ratios():
    cb = load_benchmark("chip_bench")
    if cb is None:
        pytest.skip("needs the source checkout's benchmarks/")
    stats = {"median": 100.0, "max": 400.0}
    chip = {
        "lagmpc single": {"instructions": stats},
        "daqp single": {"instructions": {"median": 400.0, "max": 800.0}},
    }
    case = {"scenario": "paper-helix", "n_z": 40, "n_rows": 152, "chip": chip}
    data = {"daqp_version": "0.0", "cases": {"paper": case}}
    text = cb.headline(data)
    assert "paper (40 × 152) 0.25× at the median, 0.50× at the max." in text

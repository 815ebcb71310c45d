"""The compiled step against the numpy reference path, on recorded closed-loop states."""

import numpy as np
import pytest

from lagmpc import CompiledMPC, DiscreteModel, Fallback, InputBounds, LaguerreMPC, StateBound
from lagmpc.quadrotor.scenarios import build, load_scenario, run

DU_TOL = 1e-9


def _recorded(cfg):
    res = run(cfg).result
    return res.states[:-1], res.reference[:-1]


def _compare(cfg, steps):
    X, R = _recorded(cfg)
    ref = build(cfg)[0]
    fast = CompiledMPC(build(cfg)[0])
    worst, fallbacks, active = 0.0, 0, 0
    for k in range(min(steps, X.shape[0])):
        x, r = np.ascontiguousarray(X[k]), np.ascontiguousarray(R[k])
        a = ref.step(x, r)
        b = fast.step(x, r)
        worst = max(worst, float(np.abs(a.du - b.du).max()))
        assert a.status is b.status and a.fallback is b.fallback, k
        fallbacks += a.fallback is Fallback.ACTIVE_SET
        active += a.n_active > 0
    return worst, fallbacks, active


def test_paper_helix_states_unconstrained_path():
    worst, _, active = _compare(load_scenario("paper-helix"), 300)
    assert worst < DU_TOL
    assert active == 0


@pytest.mark.parametrize("solver", ["hildreth", "active-set"])
def test_binding_states_with_active_constraints_and_fallbacks(solver):
    cfg = load_scenario("fast-circle", settings=[f"controller.solver='{solver}'",
                                                 "duration=8.0"])
    worst, fallbacks, active = _compare(cfg, 80)
    assert worst < DU_TOL
    assert active >= 40
    if solver == "hildreth":
        assert fallbacks >= 5  # Hildreth hits its cap there; the exact method finishes


def test_preview_and_soft_constraints_match():
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    kw = {"a": 0.6, "N": 6, "Np": 40, "R": 0.05, "preview": True, "constraint_instants": 12,
          "input_bounds": InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
          "state_bounds": [StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3)]}
    ref, fast = LaguerreMPC(plant, **kw), CompiledMPC(LaguerreMPC(plant, **kw))
    x = np.zeros(2)
    t = 0.1 * np.arange(200 + 40)
    rr = (t >= 2.0).astype(float)[:, None]
    for k in range(200):
        a = ref.step(x, rr[k + 1:k + 41])
        b = fast.step(x, rr[k + 1:k + 41])
        assert np.abs(a.du - b.du).max() < DU_TOL, k
        x = plant.A @ x + plant.B @ a.u
    assert abs(x[0] - 1.0) < 1e-2


def test_compiled_rejects_non_controller():
    with pytest.raises(TypeError, match="mpc must be a LaguerreMPC"):
        CompiledMPC(object())

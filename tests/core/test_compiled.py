"""The compiled step against the numpy reference path, on recorded closed-loop states."""

import numpy as np
import pytest

from lagmpc import (
    CompiledMPC,
    ControllerState,
    DiscreteModel,
    Fallback,
    InputBounds,
    LaguerreMPC,
    QPFailureError,
    QPStatus,
    StateBound,
)
from lagmpc.control import _kernel as kn
from lagmpc.control.compiled import kernel_data, pack, unpack
from lagmpc_quadrotor.scenarios import build, run
from lagmpc_quadrotor.scenarios import load_scenario as _load_scenario

DU_TOL = 1e-9


def load_scenario(name: str, settings: tuple[str, ...] | list[str] = ()) -> dict:
    """A scenario on the reference backend (these tests wrap its LaguerreMPC in the other
    backends themselves; the scenario default is the compiled step). Later settings win."""
    return _load_scenario(name, settings=["controller.backend='reference'", *settings])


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


@pytest.mark.slow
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


DI = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
TIGHT = {"a": 0.5, "N": 5, "Np": 40, "R": 0.01, "constraint_instants": 10,
         "input_bounds": InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
         "state_bounds": [StateBound(G=[[0.0, 1.0]], lower=-0.4, upper=0.4)]}


@pytest.mark.parametrize("policy", ["active-set", "hold", "clip"])
def test_compiled_failure_policies_match_the_reference(policy):
    """Hildreth with one sweep fails on most constrained steps: every policy, compiled and
    reference, applies the same input (the compiled step defers what it cannot finish)."""
    kw = {**TIGHT, "solver": {"method": "hildreth", "max_sweeps": 1, "on_failure": policy}}
    ref, fast = LaguerreMPC(DI, **kw), CompiledMPC(LaguerreMPC(DI, **kw))
    x, r = np.zeros(2), np.array([1.0])
    seen = set()
    for k in range(60):
        a, b = ref.step(x, r), fast.step(x, r)
        assert a.status is b.status and a.fallback is b.fallback, k
        np.testing.assert_allclose(b.du, a.du, atol=DU_TOL, rtol=0)
        np.testing.assert_allclose(b.u, a.u, atol=DU_TOL, rtol=0)
        seen.add(a.fallback)
        x = DI.A @ x + DI.B @ a.u
    expected = {"active-set": Fallback.ACTIVE_SET, "hold": Fallback.HOLD, "clip": Fallback.CLIP}
    assert expected[policy] in seen


def test_compiled_raise_policy():
    kw = {**TIGHT, "solver": {"method": "hildreth", "max_sweeps": 1, "on_failure": "raise"}}
    fast = CompiledMPC(LaguerreMPC(DI, **kw))
    with pytest.raises(QPFailureError, match="iteration_limit"):
        fast.step(np.zeros(2), np.array([1.0]))
    assert fast.u_prev[0] == 0.0  # nothing was applied


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"u_prev": [np.nan]}, "u_prev contains NaN"),
    ({"u_prev": [5.0]}, r"u_prev\[0\] = 5 is outside the input bounds"),
    ({"x_prev": [1.0]}, r"x_prev has shape \(1,\) but should be \(2,\)"),
    ({"x_prev": [np.nan, 0.0]}, "x_prev contains NaN"),
    ({"u_prev": [0.1, 0.2]}, r"u_prev has shape \(2,\)"),
])
def test_compiled_state_is_validated_like_the_reference(kwargs, match):
    ref, fast = LaguerreMPC(DI, **TIGHT), CompiledMPC(LaguerreMPC(DI, **TIGHT))
    for ctrl in (ref, fast):
        with pytest.raises(ValueError, match=match):
            ctrl.reset(**kwargs)
        state = ControllerState(np.zeros(1), None, np.zeros(ref.qp.n_rows))
        for k, v in kwargs.items():
            setattr(state, k, np.asarray(v, dtype=float))
        with pytest.raises(ValueError, match=match):
            ctrl.set_state(state)


def test_state_round_trip_between_paths():
    """A state taken from one path and given to the other continues identically."""
    ref, fast = LaguerreMPC(DI, **TIGHT), CompiledMPC(LaguerreMPC(DI, **TIGHT))
    x, r = np.zeros(2), np.array([1.0])
    for _ in range(15):
        x = DI.A @ x + DI.B @ ref.step(x, r).u
    fast.set_state(ref.get_state())
    s1, s2 = ref.get_state(), fast.get_state()
    np.testing.assert_array_equal(s1.u_prev, s2.u_prev)
    np.testing.assert_array_equal(s1.x_prev, s2.x_prev)
    np.testing.assert_array_equal(s1.multipliers, s2.multipliers)
    for _ in range(15):
        a, b = ref.step(x, r), fast.step(x, r)
        np.testing.assert_allclose(b.du, a.du, atol=DU_TOL, rtol=0)
        x = DI.A @ x + DI.B @ a.u


@pytest.mark.parametrize("preview", [False, True])
def test_kernel_layout_pack_unpack_round_trip(preview):
    mpc = LaguerreMPC(DI, **{**TIGHT, "preview": preview})
    data = kernel_data(mpc.qp)
    fb, ib = pack(data)
    back = unpack(fb, ib)
    assert back.arrays.keys() == data.arrays.keys()
    np.testing.assert_array_equal(back.dims, data.dims)
    for name in data.arrays:
        a, b = np.asarray(data.arrays[name]), back.arrays[name]
        assert b.shape == a.shape or a.size == b.size == 0, name
        np.testing.assert_array_equal(b.reshape(a.shape), a, err_msg=name)
    # the named slots address what the kernel reads
    n_rows = mpc.qp.n_rows
    hs = np.asarray(kn.fview(fb, ib, kn.FSlot.HS)).reshape(n_rows, n_rows)
    np.testing.assert_array_equal(hs, mpc.qp.data.Hs)
    assert int(ib[kn.Dim.NROWS]) == n_rows and int(ib[kn.Dim.PREVIEW]) == int(preview)


def test_compiled_without_constraints_is_the_unconstrained_gain():
    mpc = LaguerreMPC(DI, a=0.5, N=4, Np=30, R=0.1)
    fast = CompiledMPC(LaguerreMPC(DI, a=0.5, N=4, Np=30, R=0.1))
    x = np.array([0.3, -0.2])
    b = fast.step(x, np.array([1.0]))
    a = mpc.step(x, np.array([1.0]))
    K = mpc.unconstrained_gain()
    np.testing.assert_allclose(a.du, -K @ np.array([0.0, 0.0, 0.3 - 1.0]), atol=1e-10)
    np.testing.assert_allclose(b.du, a.du, atol=DU_TOL)
    assert b.status is QPStatus.OPTIMAL and b.max_violation is None

"""CompiledMPC's state, argument checks and deferred steps."""

import numpy as np
import pytest

from lagmpc import ControllerState, DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.control import CompiledMPC


def _plant():
    return DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)


def _mpc(**kw):
    kw.setdefault("input_bounds", InputBounds(u_min=-1.0, u_max=1.0))
    return LaguerreMPC(_plant(), a=0.5, N=3, Np=10, R=0.1, **kw)


def test_compiled_set_state_validation_and_round_trip():
    fast = CompiledMPC(_mpc())
    with pytest.raises(TypeError, match="Parameter state must be a ControllerState, got dict"):
        fast.set_state({})
    n_rows = fast.qp.n_rows
    with pytest.raises(ValueError, match=r"Parameter state\.multipliers must be non-negative"):
        fast.set_state(ControllerState(np.zeros(1), None, -np.ones(n_rows)))
    lam = np.linspace(0.0, 1.0, n_rows)
    fast.set_state(ControllerState(np.array([0.4]), None, lam))
    st = fast.get_state()
    np.testing.assert_allclose(st.u_prev, [0.4])
    np.testing.assert_allclose(st.multipliers, lam, rtol=1e-12, atol=1e-15)


def test_compiled_step_u_rejects_non_finite():
    fast = CompiledMPC(_mpc())
    with pytest.raises(ValueError, match="Parameter x contains NaN or inf"):
        fast.step_u(np.array([np.nan, 0.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="Parameter r contains NaN or inf"):
        fast.step_u(np.zeros(2), np.array([np.inf]))


@pytest.mark.parametrize("preview", [False, True], ids=["set-point", "preview"])
def test_compiled_step_u_refuses_wrong_lengths_and_keeps_its_state(preview):
    """A wrong-length x or r is refused by name before the kernel reads it (the kernel read
    past the array and returned a number) and changes nothing: the next good step equals
    the reference's."""
    ref, fast = _mpc(preview=preview), CompiledMPC(_mpc(preview=preview))
    r = np.ones((10, 1)) if preview else np.array([1.0])
    for x in (np.zeros(3), np.zeros(1)):
        with pytest.raises(ValueError, match=rf"Parameter x has shape \({x.size},\) but should "
                                             r"be \(2,\)"):
            fast.step_u(x, r)
    bad_r = (np.ones(9), np.ones((11, 1))) if preview else (np.zeros(0), np.zeros(2))
    want = r"\(10, 1\)" if preview else r"\(1,\)"
    for rb in bad_r:
        with pytest.raises(ValueError, match=f"Parameter r has {rb.size} elements but should "
                                             f"have shape {want}"):
            fast.step_u(np.zeros(2), rb)
    x = np.array([0.1, 0.0])
    np.testing.assert_allclose(fast.step_u(x, r), ref.step(x, r).u, atol=1e-9, rtol=0)


def test_compiled_step_converts_lists():
    ref, fast = _mpc(), CompiledMPC(_mpc())
    a = ref.step(np.array([0.1, 0.0]), np.array([1.0]))
    b = fast.step([0.1, 0], 1.0)  # a list state and a scalar reference
    np.testing.assert_allclose(b.du, a.du, atol=1e-9, rtol=0)
    assert b.status is a.status
    # a step the kernel finished reports its own status, not a deferred one
    assert fast.last_status is a.status
    assert fast.last_fallback is a.fallback
    assert fast.last_n_active == a.n_active


def test_compiled_deferred_step_reports_the_reference_result():
    from lagmpc import Fallback

    kw = {"a": 0.5, "N": 5, "Np": 40, "R": 0.01, "constraint_instants": 10,
          "input_bounds": InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
          "state_bounds": [StateBound(G=[[0.0, 1.0]], lower=-0.4, upper=0.4)],
          "solver": {"method": "hildreth", "max_sweeps": 1, "on_failure": "hold"}}
    plant = _plant()
    ref, fast = LaguerreMPC(plant, **kw), CompiledMPC(LaguerreMPC(plant, **kw))
    x, r = np.zeros(2), np.array([1.0])
    deferred = 0
    for _ in range(20):
        a = ref.step(x, r)
        fast.step_u(x, r)
        if a.fallback is Fallback.HOLD:
            deferred += 1
            assert fast.last_fallback is Fallback.HOLD
            assert fast.last_status is a.status
            assert fast.last_iterations == a.iterations
            assert fast.last_n_active == a.n_active
        x = plant.A @ x + plant.B @ a.u
    assert deferred > 0

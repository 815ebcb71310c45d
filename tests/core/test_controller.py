"""Closed loops with binding constraints, fallback policies and error paths."""

import numpy as np
import pytest

from lagmpc import (
    ClassicalMPC,
    DiscreteModel,
    Fallback,
    InputBounds,
    LaguerreBasis,
    LaguerreMPC,
    QPFailureError,
    QPStatus,
    SolverSettings,
    StateBound,
)

BOUND_TOL = 1e-9
BOUNDS = InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1)


def _run(mpc, plant, r, steps, x0=None):
    x = np.zeros(plant.n_states) if x0 is None else np.asarray(x0, float)
    us, dus, ys, results = [], [], [], []
    u_prev = mpc.u_prev
    for _ in range(steps):
        res = mpc.step(x, r)
        us.append(res.u)
        dus.append(res.u - u_prev)
        u_prev = res.u
        results.append(res)
        x = plant.A @ x + plant.B @ res.u
        ys.append(plant.C @ x)
    return np.array(us), np.array(dus), np.array(ys), results


@pytest.mark.parametrize("method", ["hildreth", "active-set"])
def test_closed_loop_respects_binding_input_and_rate_bounds(double_integrator, method):
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, R=0.01, input_bounds=BOUNDS,
                      constraint_instants=10, solver=SolverSettings(method=method))
    us, dus, ys, results = _run(mpc, double_integrator, np.array([1.0]), 150)
    assert np.all(us <= 0.5 + BOUND_TOL) and np.all(us >= -0.5 - BOUND_TOL)
    assert np.all(dus <= 0.1 + BOUND_TOL) and np.all(dus >= -0.1 - BOUND_TOL)
    # The constraints do bind: rate at its bound and input at its bound at some steps.
    assert np.sum(np.isclose(np.abs(dus), 0.1, atol=1e-9)) >= 3
    assert np.sum(np.isclose(np.abs(us), 0.5, atol=1e-9)) >= 3
    assert abs(ys[-1, 0] - 1.0) < 1e-3  # offset-free
    # Every applied input came from an optimal solve: the primary's or the exact fallback's.
    assert all(r.status is QPStatus.OPTIMAL or r.fallback is Fallback.ACTIVE_SET for r in results)
    if method == "active-set":
        assert all(r.status is QPStatus.OPTIMAL for r in results)


def test_hildreth_and_exact_give_the_same_closed_loop(double_integrator):
    kw = {"a": 0.5, "N": 5, "Np": 40, "R": 0.01, "input_bounds": BOUNDS,
          "constraint_instants": 10}
    us_h, *_ = _run(LaguerreMPC(double_integrator, solver={"method": "hildreth"}, **kw),
                    double_integrator, [1.0], 100)
    us_e, *_ = _run(LaguerreMPC(double_integrator, solver={"method": "active-set"}, **kw),
                    double_integrator, [1.0], 100)
    np.testing.assert_allclose(us_h, us_e, atol=1e-6)


def test_soft_output_bound_met_when_feasible(double_integrator):
    bound = StateBound(G=double_integrator.C, upper=0.8, names=("y",),
                       instants=range(1, 41))  # over the whole horizon: feasible
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, R=0.01, input_bounds=BOUNDS,
                      constraint_instants=10, state_bounds=[bound])
    _us, dus, ys, results = _run(mpc, double_integrator, np.array([1.0]), 150)
    assert ys[:, 0].max() <= 0.8 + 1e-6
    assert ys[-1, 0] == pytest.approx(0.8, abs=1e-3)
    assert max(float(r.slack.max()) for r in results) < 1e-6
    assert np.all(np.abs(dus) <= 0.1 + BOUND_TOL)
    # Without the bound the output overshoots 0.8.
    free = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, R=0.01, input_bounds=BOUNDS,
                       constraint_instants=10)
    assert _run(free, double_integrator, np.array([1.0]), 150)[2][:, 0].max() > 0.9


def test_soft_bound_keeps_qp_feasible_when_bound_cannot_be_met(double_integrator):
    """Start moving fast towards a bound the rate limits cannot avoid: the slack absorbs it,
    the hard bounds hold, the solver still reports optimal."""
    bound = StateBound(G=np.array([[1.0, 0.0]]), upper=0.2)
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, R=0.01, input_bounds=BOUNDS,
                      constraint_instants=10, state_bounds=[bound])
    mpc.reset(x_prev=[0.0, 2.0])
    res = mpc.step(np.array([0.15, 2.0]), np.array([1.0]))
    assert res.status is QPStatus.OPTIMAL or res.fallback is Fallback.ACTIVE_SET
    assert res.slack.max() > 0.1
    assert -0.1 - BOUND_TOL <= res.du[0] <= 0.1 + BOUND_TOL


def test_hard_state_bound_infeasible_falls_back_within_bounds(double_integrator):
    bound = StateBound(G=np.array([[1.0, 0.0]]), upper=0.2, soft=False)
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, R=0.01, input_bounds=BOUNDS,
                      constraint_instants=10, state_bounds=[bound])
    mpc.reset(x_prev=[0.0, 2.0])
    res = mpc.step(np.array([0.15, 2.0]), np.array([1.0]))
    assert res.status is not QPStatus.OPTIMAL
    assert res.fallback is Fallback.HOLD
    np.testing.assert_array_equal(res.du, [0.0])


def test_failure_policies(double_integrator):
    kw = {"a": 0.5, "N": 5, "Np": 40, "R": 0.01, "input_bounds": BOUNDS,
          "constraint_instants": 10}
    x = np.zeros(2)
    r = np.array([1.0])
    ref = LaguerreMPC(double_integrator, solver={"method": "active-set"}, **kw).step(x, r)
    assert ref.status is QPStatus.OPTIMAL and ref.n_active > 0
    # Hildreth cannot converge in one sweep here.
    kw["solver"] = {"method": "hildreth", "max_sweeps": 1}
    ex = LaguerreMPC(double_integrator, **kw).step(x, r)
    assert ex.status is QPStatus.ITERATION_LIMIT and ex.fallback is Fallback.ACTIVE_SET
    np.testing.assert_allclose(ex.u, ref.u, atol=1e-12)
    kw["solver"] = {"method": "hildreth", "max_sweeps": 1, "on_failure": "hold"}
    hold = LaguerreMPC(double_integrator, **kw).step(x, r)
    assert hold.fallback is Fallback.HOLD and hold.du[0] == 0.0
    kw["solver"] = {"method": "hildreth", "max_sweeps": 1, "on_failure": "clip"}
    clip = LaguerreMPC(double_integrator, **kw).step(x, r)
    assert clip.fallback is Fallback.CLIP and abs(clip.du[0]) <= 0.1 + BOUND_TOL
    kw["solver"] = {"method": "hildreth", "max_sweeps": 1, "on_failure": "raise"}
    with pytest.raises(QPFailureError, match="iteration_limit"):
        LaguerreMPC(double_integrator, **kw).step(x, r)


def test_duplicate_rows_are_merged(double_integrator):
    """At m = 0 the u row and the Delta u row of one input are parallel: one row remains,
    with the tighter right-hand side."""
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=40, input_bounds=BOUNDS,
                      constraint_instants=[0])
    cons = mpc.constraints
    assert cons.n_rows == 2
    gamma = cons.rhs(np.array([1.0, 0.45, 0.0, 0.0, 0.0, 0.0]))  # u(k-1) = 0.45
    np.testing.assert_allclose(sorted(gamma / np.abs(cons.M[:, 0] / 0.75 ** 0.5)),
                               sorted([0.05, 0.1]), atol=1e-12)


def test_classical_mpc_shares_the_interface(double_integrator):
    mpc = ClassicalMPC(double_integrator, Nc=8, Np=40, R=0.01, input_bounds=BOUNDS)
    _us, dus, ys, _ = _run(mpc, double_integrator, np.array([1.0]), 120)
    assert np.all(np.abs(dus) <= 0.1 + BOUND_TOL)
    assert abs(ys[-1, 0] - 1.0) < 1e-3


def test_preview_equals_stacked_least_squares(double_integrator):
    """With the full pulse basis (a = 0, N = Np) the preview controller's first move equals
    the optimum of the explicitly stacked tracking problem (Wang ch. 1 matrices)."""
    from lagmpc import augment

    Np = 40
    aug = augment(double_integrator)
    Phi = np.zeros((Np, Np))
    for i in range(Np):
        for j in range(i + 1):
            Phi[i, j] = (aug.C @ np.linalg.matrix_power(aug.A, i - j) @ aug.B)[0, 0]
    r = np.zeros(Np)
    r[10:] = 1.0  # a step 11 samples ahead
    du_ref = np.linalg.solve(Phi.T @ Phi + 0.01 * np.eye(Np), Phi.T @ r)
    mpc = LaguerreMPC(double_integrator, a=0.0, N=Np, Np=Np, R=0.01, preview=True)
    res = mpc.step(np.zeros(2), r[:, None])
    np.testing.assert_allclose(res.eta, du_ref, rtol=1e-8, atol=1e-10)
    # The set-point controller does not see the step at all.
    sp = LaguerreMPC(double_integrator, a=0.0, N=Np, Np=Np, R=0.01)
    assert sp.step(np.zeros(2), np.array([0.0])).du[0] == 0.0


def test_mimo_with_per_input_basis(mimo_plant):
    basis = LaguerreBasis((0.3, 0.8), (3, 7))
    mpc = LaguerreMPC(mimo_plant, basis=basis, Np=30, R=[0.1, 0.5],
                      input_bounds=InputBounds(du_min=-0.2, du_max=0.2))
    _us, dus, ys, _ = _run(mpc, mimo_plant, np.array([1.0, -1.0]), 200)
    assert np.all(np.abs(dus) <= 0.2 + BOUND_TOL)
    np.testing.assert_allclose(ys[-1], [1.0, -1.0], atol=1e-3)


# ---------------------------------------------------------------------- error paths
@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    ({"a": 1.2, "N": 3, "Np": 10}, ValueError, r"a must be in \[0, 1\)"),
    ({"a": 0.5, "N": 0, "Np": 10}, ValueError, "N must be >= 1"),
    ({"a": 0.5, "N": 3, "Np": 0}, ValueError, "Np must be >= 1"),
    ({"a": 0.5, "N": 3, "Np": 10, "Q": -np.eye(1)}, ValueError,
     "Q must be positive semi-definite"),
    ({"a": 0.5, "N": 3, "Np": 10, "Q": np.eye(2)}, ValueError, r"Q has shape \(2, 2\)"),
    ({"a": 0.5, "N": 3, "Np": 10, "R": 0.0}, ValueError, "R must be positive definite"),
    ({"a": 0.5, "N": 3, "Np": 10, "R": [1.0, 2.0]}, ValueError, r"R has shape \(2,\)"),
    ({"a": 0.5, "N": 3, "Np": 10, "alpha": 0.9}, ValueError, "alpha must be"),
    ({"a": 0.5, "N": 3, "Np": 10, "input_bounds": InputBounds(u_min=1.0, u_max=0.0)},
     ValueError, r"u_min\[0\] = 1 exceeds upper bound u_max\[0\] = 0"),
    ({"a": 0.5, "N": 3, "Np": 10, "input_bounds": InputBounds(u_min=[0.0, 1.0])},
     ValueError, r"u_min has shape \(2,\) but should be \(1,\)"),
    ({"a": 0.5, "N": 3, "Np": 10, "solver": {"sweeps": 3}}, TypeError,
     "Unknown solver option 'sweeps'"),
    ({"a": 0.5, "N": 3, "Np": 10, "solver": {"method": "magic"}}, ValueError,
     "method must be one of"),
    ({"a": 0.5, "N": 3, "Np": 10, "constraint_instants": [0, 12]}, ValueError,
     "instant 12 beyond the prediction horizon"),
    ({"basis": LaguerreBasis((0.5, 0.5), (2, 2)), "Np": 10}, ValueError,
     "basis has 2 inputs but the model has 1"),
    ({"Np": 10}, TypeError, "Give either basis"),
])
def test_controller_errors(double_integrator, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        LaguerreMPC(double_integrator, **kwargs)


def test_state_bound_errors():
    with pytest.raises(ValueError, match=r"lower\[0\] = 1 exceeds upper bound upper\[0\] = 0"):
        StateBound(G=np.eye(1), lower=1.0, upper=0.0)
    with pytest.raises(ValueError, match="penalty must be > 0"):
        StateBound(G=np.eye(1), upper=1.0, penalty=0.0)
    with pytest.raises(ValueError, match="G contains NaN"):
        StateBound(G=[[np.nan]], upper=1.0)


def test_step_errors(double_integrator):
    mpc = LaguerreMPC(double_integrator, a=0.5, N=3, Np=10)
    with pytest.raises(ValueError, match="x contains NaN"):
        mpc.step(np.array([np.nan, 0.0]), np.array([1.0]))
    with pytest.raises(ValueError, match="x contains inf"):
        mpc.step(np.array([np.inf, 0.0]), np.array([1.0]))
    with pytest.raises(ValueError, match=r"x has shape \(3,\) but should be \(2,\)"):
        mpc.step(np.zeros(3), np.array([1.0]))
    with pytest.raises(ValueError, match=r"r has shape \(2,\) but should be \(1,\)"):
        mpc.step(np.zeros(2), np.array([1.0, 2.0]))
    pv = LaguerreMPC(double_integrator, a=0.5, N=3, Np=10, preview=True)
    with pytest.raises(ValueError, match=r"should be \(10, 1\)"):
        pv.step(np.zeros(2), np.zeros((5, 1)))
    with pytest.raises(TypeError, match="Unknown ClassicalMPC option 'a'"):
        ClassicalMPC(double_integrator, Nc=3, Np=10, a=0.5)
    with pytest.raises(ValueError, match="Nc = 12 exceeds"):
        ClassicalMPC(double_integrator, Nc=12, Np=10)


def test_model_dimension_mismatch_in_state_bound(double_integrator):
    with pytest.raises(ValueError, match=r"G of a StateBound has shape \(1, 3\)"):
        LaguerreMPC(double_integrator, a=0.5, N=3, Np=10,
                    state_bounds=[StateBound(G=np.ones((1, 3)), upper=1.0)])


def test_accepts_continuous_model_with_dt():
    import scipy.signal

    ss = scipy.signal.StateSpace([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], [[0]])
    mpc = LaguerreMPC(ss, a=0.5, N=3, Np=10, dt=0.1)
    assert isinstance(mpc.plant, DiscreteModel) and mpc.plant.dt == 0.1


def test_exponential_weighting_keeps_predicted_moves_within_bounds(double_integrator):
    """With alpha > 1 the constraint rows at instant m are scaled by alpha^m (time, not
    coefficient index): the *predicted* moves and inputs at every constrained instant obey
    the bounds, checked by rebuilding them from eta with the unscaled basis times alpha^m."""
    from lagmpc import LaguerreBasis

    alpha, Np, inst = 1.2, 60, 15
    mpc = LaguerreMPC(double_integrator, a=0.5, N=5, Np=Np, R=0.01, alpha=alpha,
                      input_bounds=BOUNDS, constraint_instants=inst)
    res = mpc.step(np.zeros(2), np.array([1.0]))
    assert res.n_active > 0
    G = LaguerreBasis.uniform(1, a=0.5, N=5).moves(inst)
    du = np.array([alpha**m * G[m, 0] @ res.eta for m in range(inst)])
    u = np.cumsum(du)
    assert np.all(np.abs(du) <= 0.1 + 1e-9)
    assert np.all(np.abs(u) <= 0.5 + 1e-9)
    assert np.isclose(np.abs(du).max(), 0.1, atol=1e-9)  # a rate bound binds in the prediction


@pytest.mark.parametrize("method", ["active-set", "hildreth"])
@pytest.mark.parametrize("bounds", [
    InputBounds(u_min=0.2, u_max=0.2, du_min=-1.0, du_max=1.0),
    InputBounds(u_min=-1.0, u_max=1.0, du_min=0.0, du_max=0.0),
], ids=["u fixed", "du fixed"])
def test_equal_bounds_are_feasible(double_integrator, bounds, method):
    """Equal lower and upper bounds pin the input: a feasible QP, never INFEASIBLE or held
    for lack of a solution."""
    mpc = LaguerreMPC(double_integrator, a=0.5, N=4, Np=30, R=0.1, input_bounds=bounds,
                      solver={"method": method})
    mpc.reset(u_prev=[0.2])
    x = np.zeros(2)
    for _ in range(20):
        res = mpc.step(x, np.array([1.0]))
        assert res.status is not QPStatus.INFEASIBLE
        assert res.fallback in (Fallback.NONE, Fallback.ACTIVE_SET)
        assert res.u[0] == pytest.approx(0.2, abs=1e-12)
        x = double_integrator.A @ x + double_integrator.B @ res.u

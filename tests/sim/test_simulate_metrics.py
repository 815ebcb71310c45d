import dataclasses
import json

import numpy as np
import pytest

from lagmpc import InputBounds, LaguerreMPC
from lagmpc.sim.metrics import compute_metrics
from lagmpc.sim.plant import LinearPlant
from lagmpc.sim.simulate import ExitStatus, simulate


def test_metrics_against_hand_computation(double_integrator):
    mpc = LaguerreMPC(double_integrator, a=0.5, N=4, Np=30, R=0.1,
                      input_bounds=InputBounds(u_min=-1, u_max=1, du_min=-0.3, du_max=0.3))
    res = simulate(mpc, LinearPlant(double_integrator),
                   lambda t: np.sin(0.5 * t)[:, None], duration=20.0)
    assert res.exit_status is ExitStatus.COMPLETED and res.n_steps == 200
    e = np.sin(0.5 * res.t) - res.states[:, 0]
    m = compute_metrics(res, InputBounds(u_min=-1, u_max=1, du_min=-0.3, du_max=0.3),
                        channels=(0,), transient=5.0)
    assert m.rmse[0] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)
    assert m.mae[0] == pytest.approx(np.mean(np.abs(e)), rel=1e-12)
    assert m.mean_error[0] == pytest.approx(abs(np.mean(e)), rel=1e-12)
    assert m.max_error[0] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    st = res.t >= 5.0
    assert m.rmse_steady[0] == pytest.approx(np.sqrt(np.mean(e[st] ** 2)), rel=1e-12)
    assert m.rmse[0] ** 2 <= m.max_error[0] * m.mae[0] + 1e-15
    assert m.u_margin_high[0] == pytest.approx(np.min(1 - res.inputs[:, 0]))
    assert m.du_margin_low[0] == pytest.approx(np.min(res.du[:, 0] + 0.3))
    np.testing.assert_allclose(res.du[0], res.inputs[0])  # u(-1) = 0


def test_divergence_is_reported(double_integrator):
    # An absurd reference drives the state past the divergence threshold.
    mpc = LaguerreMPC(double_integrator, a=0.5, N=4, Np=30, R=1e-4)
    res = simulate(mpc, LinearPlant(double_integrator), lambda t: 1e6 * np.ones((t.size, 1)),
                   duration=50.0, divergence_threshold=1e3)
    assert res.exit_status is ExitStatus.DIVERGED
    assert res.n_steps < 500
    assert res.states.shape[0] == res.n_steps + 1


def test_metrics_of_stopped_runs_are_none_with_the_reason(double_integrator):
    """A run stopped early: a non-finite output leaves every tracking metric None (they were
    NaN) with one note giving its time; a run stopped before the transient (finite) keeps
    its whole-run metrics and says that it stopped, not that its duration was short."""
    mpc = LaguerreMPC(double_integrator, a=0.5, N=4, Np=30, R=1e-4)
    res = simulate(mpc, LinearPlant(double_integrator), lambda t: 1e6 * np.ones((t.size, 1)),
                   duration=50.0, divergence_threshold=1e3)
    assert res.exit_status is ExitStatus.DIVERGED
    m = compute_metrics(res, transient=40.0)
    assert m.rmse is not None and m.rmse_steady is None
    assert m.notes == (f"the run stopped at t = {res.t[-1]:g} s, before the transient of 40 s "
                       "ended: steady-state metrics not computed",)
    states = res.states.copy()
    states[-1] = np.nan  # as a run stopped by a non-finite state records it
    bad = dataclasses.replace(res, states=states, outputs=states @ double_integrator.C.T,
                              exit_status=ExitStatus.NON_FINITE)
    m = compute_metrics(bad, transient=0.0)
    for name in ("rmse", "mae", "mean_error", "max_error", "rmse_steady",
                 "max_error_steady"):
        assert getattr(m, name) is None, name
    assert m.notes == (f"non-finite output at t = {res.t[-1]:g} s: tracking metrics not "
                       "computed",)
    json.dumps(m.to_dict(), allow_nan=False)


def test_simulate_errors(double_integrator):
    mpc = LaguerreMPC(double_integrator, a=0.5, N=4, Np=30)
    with pytest.raises(ValueError, match="duration must be a positive"):
        simulate(mpc, LinearPlant(double_integrator), lambda t: t[:, None], duration=-1.0)
    with pytest.raises(ValueError, match=r"reference returned shape \(11, 2\)"):
        simulate(mpc, LinearPlant(double_integrator), lambda t: np.zeros((t.size, 2)),
                 duration=1.0)

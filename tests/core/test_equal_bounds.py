"""Equal bounds (u_min = u_max, or du_min = du_max) with an ill-conditioned Laguerre pole.

Equal bounds pin the input at every constraint instant: the QP's only feasible moves are
those of the pinned value, a vertex where each bound row meets its exact opposite. With the
pole a = 0.5 and N = 4 of the tests in ``test_controller.py`` the pinned rows are well
conditioned. With a larger pole (a >= 0.6 for N = 6, a = 0.9 already for N = 4) the
multipliers of the vertex reach 1e5-1e18, the rounding of the slacks exceeds the violation
tolerance, and Goldfarb-Idnani took the opposite of an active row for a violated row that
the active ones cannot help: it certified the QP infeasible, on every backend, and the step
was held with status INFEASIBLE (``Delta u = 0`` is feasible, and is what was applied).
"""

from __future__ import annotations

import numpy as np
import pytest

from lagmpc import CompiledMPC, Fallback, InputBounds, LaguerreMPC, QPStatus

CASES = [(0.8, 5, 0.1), (0.9, 4, 10.0), (0.7, 6, 10.0)]
"""(pole a, Laguerre terms N, initial position): each held with INFEASIBLE before."""


def _kw(a, N):
    return {"a": a, "N": N, "Np": 30, "R": 0.1, "input_bounds": InputBounds(u_min=0, u_max=0)}


def _fly(ctrl, plant, x0, steps=10):
    x = np.array([x0, 0.0])
    for _ in range(steps):
        res = ctrl.step(x, np.array([1.0]))
        yield res
        x = plant.A @ x + plant.B @ res.u


@pytest.mark.parametrize(("a", "N", "x0"), CASES)
@pytest.mark.parametrize("backend", ["reference", "compiled"])
def test_pinned_input_is_solved_by_the_active_set_method(double_integrator, a, N, x0, backend):
    mpc = LaguerreMPC(double_integrator, **_kw(a, N))
    ctrl = CompiledMPC(mpc) if backend == "compiled" else mpc
    for res in _fly(ctrl, double_integrator, x0):
        assert res.status is QPStatus.OPTIMAL and res.fallback is Fallback.NONE
        assert res.u[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("a", "N", "x0"), CASES)
def test_pinned_input_with_hildreth_ends_in_the_active_set_fallback(double_integrator, a, N,
                                                                    x0):
    """Hildreth's dual is degenerate on the opposite rows and may stop at its sweep cap; the
    exact fallback then solves the step (never INFEASIBLE, never held)."""
    ctrl = LaguerreMPC(double_integrator, **_kw(a, N), solver={"method": "hildreth"})
    for res in _fly(ctrl, double_integrator, x0):
        assert res.status is not QPStatus.INFEASIBLE
        assert res.fallback in (Fallback.NONE, Fallback.ACTIVE_SET)
        assert res.u[0] == pytest.approx(0.0, abs=1e-12)


def test_pinned_input_is_solved_by_the_generated_c_step(double_integrator, tmp_path):
    from lagmpc.codegen import CController, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    for a, N, x0 in CASES[:2]:
        for gram in (True, False):  # the warm dual active-set method, Goldfarb-Idnani alone
            ctrl = CController(LaguerreMPC(double_integrator, **_kw(a, N)),
                               cache_dir=tmp_path, store_gram=gram)
            for res in _fly(ctrl, double_integrator, x0):
                assert res.status is QPStatus.OPTIMAL, (a, N, gram)
                assert res.u[0] == pytest.approx(0.0, abs=1e-12)


def _fly_single_without_gram(plant, tmp_path):
    from lagmpc.codegen import CController, find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    for a, N, x0 in CASES:
        ctrl = CController(LaguerreMPC(plant, **_kw(a, N)), cache_dir=tmp_path,
                           precision="single", store_gram=False)
        yield from ((a, N, res) for res in _fly(ctrl, plant, x0))


def test_pinned_input_single_precision_applies_the_pinned_value(double_integrator, tmp_path):
    """Single precision without the Gram (Goldfarb-Idnani on the rows' signals): whatever the
    status, the applied input is the pinned value and the step is never called infeasible."""
    for a, N, res in _fly_single_without_gram(double_integrator, tmp_path):
        assert res.status is not QPStatus.INFEASIBLE, (a, N)
        assert res.u[0] == 0.0, (a, N)


@pytest.mark.xfail(strict=True, reason="single precision without the Gram: on the pinned "
                   "vertices of a = 0.8, N = 5 and a = 0.7, N = 6 (multipliers 1e5-1e18) "
                   "Goldfarb-Idnani on the signals stops with NUMERICAL_ERROR and the step "
                   "holds u = 0, which is the pinned value; a = 0.9, N = 4 is solved")
def test_pinned_input_single_precision_is_solved(double_integrator, tmp_path):
    for a, N, res in _fly_single_without_gram(double_integrator, tmp_path):
        assert res.status is QPStatus.OPTIMAL, (a, N)

"""Goldfarb-Idnani on the rows' signals: the generated primary solver without the Gram
matrix (the small-memory flight configuration).

Oracles: the reference step (:meth:`lagmpc.control.online.OnlineQP.step`, double precision,
Goldfarb-Idnani restarted from the unconstrained point every step), to ``DU_TOL`` on ``du``
with equal status, fallback and active count; the design's own rows for the signal form
(an exact identity, to rounding); the definition of an active-set change for the iteration
counts (a step whose QP is the previous one's makes none).
"""

import numpy as np
import pytest

from lagmpc import DiscreteModel, InputBounds, LaguerreMPC, StateBound
from lagmpc.codegen import CController, build_shared, find_compiler, generate
from lagmpc.codegen._signals import CLASSES, row_signals
from lagmpc.control.compiled import kernel_data
from lagmpc.sim import simulate
from lagmpc_quadrotor.scenarios import build, load_scenario, run
from recording import Recorder

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")

DU_TOL = 1e-9
TIGHT = ["duration=8.0", "controller.solver='active-set'"]  # fast-circle: rates and tilt bind
PLANT = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("codegen-signals")


@pytest.fixture(scope="module")
def tight():  # (the reference step: the comparisons count its iterations)
    cfg = load_scenario("fast-circle", settings=[*TIGHT, "controller.backend='reference'"])
    ctrl, plant, traj, _ = build(cfg)
    rec = Recorder(ctrl)
    simulate(rec, plant, traj.outputs, duration=cfg["duration"], divergence_threshold=1e3)
    return cfg, np.array(rec.X), np.array(rec.R)


def _toy(*, preview=False, soft=True, upper=0.3):
    return LaguerreMPC(
        PLANT, a=0.6, N=6, Np=40, R=0.05, preview=preview, constraint_instants=12,
        solver={"method": "active-set"},
        input_bounds=InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
        state_bounds=[StateBound(G=[[1.0, 0.0]], upper=upper, soft=False,
                                 instants=range(1, 13)),
                      StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3, soft=soft)])


@pytest.mark.parametrize("design", ["realistic", "toy-preview"])
def test_signal_form_reproduces_the_rows(design):
    mpc = (build(load_scenario("realistic-circle"))[0].controller if design == "realistic"
           else _toy(preview=True))
    qp = mpc.qp
    data = kernel_data(qp)
    sig = row_signals(data)
    ne, d = qp.n_eta, qp.data
    G = sig.ca[:, None] * sig.SW[sig.sa] + sig.cb[:, None] * sig.SW[sig.sb]
    Mz = sig.ca[:, None] * sig.SZ[sig.sa] + sig.cb[:, None] * sig.SZ[sig.sb]
    assert np.abs(G - d.G[:, :ne]).max() <= 1e-12
    assert np.abs(Mz - d.Ms[:, :ne]).max() <= 1e-12 * np.abs(d.Ms).max()
    rows = np.arange(qp.n_rows)
    if qp.n_slack:
        has = np.abs(d.Ms[:, ne:]).max(axis=1) > 0
        assert np.array_equal(d.G[rows[has], ne + sig.js[has]], sig.gs[has])
        assert np.array_equal(d.Ms[rows[has], ne + sig.js[has]], sig.cz[has])
    # the clamped rows: no eta part, a negative coefficient on one slack (the soft bounds'
    # s >= 0 rows merged with their first instant)
    eta_free = np.abs(d.G[:, :ne]).max(axis=1) == 0
    assert np.array_equal(sig.clamp, rows[eta_free & (sig.gs < 0)])
    assert np.array_equal(np.sort(sig.order), rows)  # the classes partition the rows
    assert sig.class_ends[-1] == qp.n_rows and len(sig.class_ends) == 2 * len(CLASSES)
    ends = (0, *sig.class_ends)
    for c in range(len(CLASSES)):  # a pair: the same signals, negated coefficients
        for a, b in sig.order[ends[2 * c]:ends[2 * c + 1]].reshape(-1, 2):
            assert (sig.sa[a], sig.sb[a], sig.js[a], sig.cz[a]) == (sig.sa[b], sig.sb[b],
                                                                     sig.js[b], sig.cz[b])
            assert sig.ca[b] == -sig.ca[a] and sig.cb[b] == -sig.cb[a]
    if design == "realistic":
        assert sig.clamp.size == qp.n_slack == 10
        assert sig.n_signals < 0.4 * qp.n_rows  # (272 signals for 750 rows)


def _side_by_side(ref, c, X, R):
    worst, out = 0.0, []
    for k in range(X.shape[0]):
        a, b = ref.step(X[k], R[k]), c.step(X[k], R[k])
        worst = max(worst, float(np.abs(a.du - b.du).max()))
        assert (a.status, a.fallback, a.n_active) == (b.status, b.fallback, b.n_active), k
        out.append((a, b))
    return worst, out


def test_double_precision_equals_the_reference_on_a_binding_flight(cache, tight):
    # fast-circle with its rate and soft tilt limits binding: each controller keeps its own
    # memory (the C step its kept factor), both fed the recorded states
    cfg, X, R = tight
    c = CController(build(cfg)[0], store_gram=False, cache_dir=cache)
    assert not c.warm_dual_active_set
    worst, out = _side_by_side(build(cfg)[0], c, X, R)
    assert worst < DU_TOL
    assert sum(a.n_active > 0 for a, _ in out) >= 40
    # warm from the kept factor: fewer changes than the reference's restarts
    assert sum(b.iterations for _, b in out) < 0.5 * sum(a.iterations for a, _ in out)


def _steady(mpc, r, steps):
    x, out = np.zeros(2), []
    for _ in range(steps):
        res = mpc.step(x, r)
        out.append(res)
        x = PLANT.A @ x + PLANT.B @ res.u
    return out


@pytest.mark.parametrize("preview", [False, True], ids=["set-point", "preview"])
def test_a_step_whose_qp_is_unchanged_makes_no_change(cache, preview):
    # A reference beyond the hard position bound: at rest on the bound the position rows are
    # active, and so is the soft rate bound's clamped row (its slack at 0). The QP then
    # repeats from step to step: warm from the kept factor the C step makes no active-set
    # change (iterations = changes), where the reference's Goldfarb-Idnani adds every row
    # again; before the clamped start and the kept factor it did too.
    r = np.full((40, 1), 0.6) if preview else np.array([0.6])
    ref = _steady(_toy(preview=preview), r, 150)
    c = CController(_toy(preview=preview), store_gram=False, cache_dir=cache)
    got = _steady(c, r, 150)
    for a, b in zip(ref, got, strict=True):
        assert np.abs(a.du - b.du).max() < DU_TOL
        assert (a.status, a.fallback, a.n_active) == (b.status, b.fallback, b.n_active)
    tail = list(zip(ref, got, strict=True))[-20:]
    assert all(a.n_active >= 2 and a.iterations >= 2 for a, _ in tail)
    assert all(b.iterations == 0 for _, b in tail)


def test_clamped_start_is_optimal_without_iterations(cache):
    # Hover at rest with only the soft rate bound's rows: every slack sits on its s >= 0 row
    # (merged with the first instant, which the moves cannot change), so the unconstrained
    # point is infeasible at every step, and the reference adds those rows one by one. The
    # clamped start (each slack at its lower bound) is the optimum: no iteration at all.
    def mpc():
        return LaguerreMPC(PLANT, a=0.6, N=6, Np=40, R=0.05, solver={"method": "active-set"},
                           state_bounds=[StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3)])

    ref, c = mpc(), CController(mpc(), store_gram=False, cache_dir=cache)
    for k in range(30):
        a, b = ref.step(np.zeros(2), np.array([0.1])), c.step(np.zeros(2), np.array([0.1]))
        assert np.abs(a.du - b.du).max() < DU_TOL, k
        assert (a.status, a.n_active) == (b.status, b.n_active), k
        assert a.iterations >= 1 and b.iterations == 0, k


@pytest.mark.parametrize("screen", ["0.0", "1e30"], ids=["every-step-recentres", "no-screening"])
def test_screening_never_changes_the_solution(cache, tight, screen):
    # The screening margin decides which rows are evaluated, never the answer: with a
    # margin of 0 (certificates fail and the centre moves, a pass over every row) and with
    # every row a candidate, the flight equals the reference.
    cfg, X, R = tight
    code = generate(build(cfg)[0], cache / f"screen-{screen}", store_gram=False)
    src = code.files["source"]
    text = src.read_text("utf-8")
    line = next(t for t in text.splitlines() if t.startswith("#define GI_SCREEN "))
    src.write_text(text.replace(line, f"#define GI_SCREEN ((real){screen})"), "utf-8")
    c = CController(build(cfg)[0], store_gram=False, library=build_shared(code))
    worst, _ = _side_by_side(build(cfg)[0], c, X, R)
    assert worst < DU_TOL


def test_single_precision_flies_the_realistic_design_in_closed_loop(cache):
    # the flight controller's configuration in the scenario's loop (sensors, Kalman filter,
    # lag, delay, wind): it completes as the reference does, with the same steady error
    cfg = load_scenario("realistic-circle", settings=["duration=30.0"])
    ref = run(cfg)
    c = CController(build(cfg)[0].controller, precision="single", store_gram=False,
                    cache_dir=cache)
    got = run(cfg, controller=c)
    assert ref.result.success and got.result.success
    assert ref.metrics.rmse_steady is not None
    assert np.allclose(got.metrics.rmse_steady, ref.metrics.rmse_steady, rtol=0.05, atol=2e-3)


@pytest.mark.parametrize("policy", ["active-set", "hold"])
def test_the_cap_bounds_every_step_and_the_applied_input_stays_feasible(cache, tight, policy):
    # A generation-time cap of 2 active-set changes per step, the cold start included: no
    # step makes more; a capped step reports ITERATION_LIMIT and applies GI's last iterate
    # projected onto the hard bounds (fallback CLIP; HOLD, du = 0, with on_failure="hold"),
    # and the next step goes on from the kept factor.
    _, X, R = tight
    cfg = load_scenario("fast-circle", settings=[*TIGHT, f"controller.on_failure='{policy}'"])
    mpc = build(cfg)[0]
    b = mpc.qp.bounds
    c = CController(build(cfg)[0], store_gram=False, max_changes=2, cache_dir=cache)
    capped, u_prev = 0, np.zeros(mpc.qp.n_u)
    for k in range(X.shape[0]):
        res = c.step(X[k], R[k])
        assert res.iterations <= 2, k
        assert np.all(res.u >= b.u_min - 1e-12) and np.all(res.u <= b.u_max + 1e-12), k
        assert np.all(res.du >= b.du_min - 1e-12) and np.all(res.du <= b.du_max + 1e-12), k
        assert np.allclose(res.u - u_prev, res.du, atol=1e-12), k
        if res.status.value == "iteration_limit":
            capped += 1
            assert res.fallback.value == ("clip" if policy == "active-set" else "hold"), k
            if policy == "hold":
                assert np.all(res.du == 0.0), k
        else:
            assert res.status.value == "optimal" and res.fallback.value == "none", k
        u_prev = res.u
    assert capped >= 5
    assert c.get_state().multipliers.max(initial=0.0) >= 0.0


def test_max_changes_is_validated(cache):
    with pytest.raises(ValueError, match="max_changes"):
        generate(_toy(), cache / "bad", max_changes=0)
    with pytest.raises(ValueError, match="max_changes"):
        generate(_toy(), cache / "bad", max_changes=2.5)

"""The generated C step against the Python reference step (``LaguerreMPC.step``).

Oracle: the reference step of :class:`lagmpc.control.online.OnlineQP` (numpy, scipy's
triangular solves), which shares no code with the generated C. The 1e-9 tolerance on ``du``
is the one the compiled numba step is held to: both sides solve the same QP exactly, so they
differ by rounding only (observed ~1e-12); a wrong active set or policy gives differences of
order the moves themselves (1e-3..1).
"""

import subprocess

import numpy as np
import pytest

from lagmpc import (
    CompiledMPC,
    DiscreteModel,
    InputBounds,
    LaguerreMPC,
    QPFailureError,
    StateBound,
)
from lagmpc.codegen import (
    CController,
    build_executable,
    build_shared,
    find_compiler,
    generate,
    write_states,
)
from lagmpc.codegen.build import STRICT_FLAGS
from lagmpc.jit import HAVE_NUMBA
from lagmpc.sim import compute_metrics, simulate
from lagmpc_quadrotor.scenarios import build, run
from lagmpc_quadrotor.scenarios import load_scenario as _load_scenario
from lagmpc_quadrotor.scenarios.build import TRACKED, scenario_input_bounds
from recording import Recorder


def load_scenario(name: str, settings: tuple[str, ...] | list[str] = ()) -> dict:
    """A scenario on the reference backend (these tests wrap its LaguerreMPC in the other
    backends themselves; the scenario default is the compiled step). Later settings win."""
    return _load_scenario(name, settings=["controller.backend='reference'", *settings])

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")

DU_TOL = 1e-9
TIGHT = ["duration=8.0"]  # fast-circle: input-rate and soft tilt limits bind


def _record(cfg):
    ctrl, plant, traj, _ = build(cfg)
    rec = Recorder(ctrl)
    simulate(rec, plant, traj.outputs, duration=cfg["duration"], divergence_threshold=1e3)
    return np.array(rec.X), np.array(rec.R)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("codegen")


@pytest.fixture(scope="module")
def tight_states():
    return _record(load_scenario("fast-circle", settings=TIGHT))


@pytest.fixture(scope="module")
def paper_states():
    return _record(load_scenario("paper-helix", settings=["duration=30.0"]))


def _replay(cfg, X, R, cache, *, expect_raise=False, store_gram=None):
    """Reference and C step on the same recorded states; returns worst |du| gap and counts.

    Iterations: Hildreth's sweeps equal the reference's. The active-set primary of the C step
    with the Gram stored is the warm-started dual active-set method of the numba step (the
    reference restarts Goldfarb-Idnani every step): its changes are compared with the numba
    step.s (when numba is installed)."""
    ref = build(cfg)[0]
    c = CController(build(cfg)[0], cache_dir=cache, store_gram=store_gram)
    warm_solver = (cfg["controller"].get("solver", "active-set") != "hildreth"
                   and c.warm_dual_active_set)
    twin = CompiledMPC(build(cfg)[0]) if warm_solver and HAVE_NUMBA else None
    n_same = 0
    worst, counts = 0.0, {"constrained": 0, "fallback": 0, "raised": 0}
    for k in range(X.shape[0]):
        try:
            a = ref.step(X[k], R[k])
        except QPFailureError:
            with pytest.raises(QPFailureError):
                c.step(X[k], R[k])
            assert np.array_equal(ref.u_prev, c.u_prev), k  # input held, memory kept
            counts["raised"] += 1
            counts["constrained"] += 1
            continue
        b = c.step(X[k], R[k])
        worst = max(worst, float(np.abs(a.du - b.du).max()))
        assert (a.fallback, a.n_active) == (b.fallback, b.n_active), k
        if not warm_solver:
            assert a.iterations == b.iterations, k
        elif twin is not None:
            n_same += twin.step(X[k], R[k]).iterations == b.iterations
        assert (a.status is b.status) or (a.status.value == "infeasible"), k
        counts["constrained"] += a.n_active > 0 or a.fallback.value != "none"
        counts["fallback"] += a.fallback.value != "none"
    if twin is not None:  # (rounding may flip a tie between two rows now and then)
        assert n_same >= 0.95 * X.shape[0], (n_same, X.shape[0])
    assert expect_raise == (counts["raised"] > 0)
    return worst, counts


def _toy(preview, soft):
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    return plant, LaguerreMPC(
        plant, a=0.6, N=6, Np=40, R=0.05, preview=preview, constraint_instants=12,
        input_bounds=InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
        state_bounds=[StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3, soft=soft)])


@pytest.mark.slow
def test_generated_code_compiles_strict_and_example_runs(cache):
    for name, prec, gram in (("paper-helix", "single", None), ("fast-circle", "double", None),
                             ("paper-helix", "single", True)):  # (n_z = 40: 4 | n_z)
        mpc = build(load_scenario(name))[0]
        code = generate(mpc, cache / f"strict-{name}-{prec}-{gram}", precision=prec,
                        store_gram=gram)
        exe = build_executable(code, "example", flags=STRICT_FLAGS)
        out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
        assert f"workspace {code.workspace_bytes} bytes" in out
        assert f"constant data {code.data_bytes} bytes" in out
        build_shared(code)  # the default flags are the strict ones plus -fPIC
    for preview in (True, False):
        code = generate(_toy(preview, soft=True)[1], cache / f"strict-toy-{preview}",
                        store_gram=False)
        build_executable(code, "bench", flags=STRICT_FLAGS)


def test_paper_single_precision_fits_64_kib(cache):
    code = generate(build(load_scenario("paper-circle"))[0], cache / "size", precision="single")
    assert code.total_bytes <= 64 * 1024


def _plan_rhs(plan, n_rows, p):
    """The generated right-hand-side evaluation (rhs_rows, scatter, min) in numpy."""
    vals, off = [], 0
    for cols, n_c in plan.classes:
        block = plan.Tc[off:off + n_c * len(cols)].reshape(len(cols), n_c)
        vals.append(sum((block[q] * p[c] for q, c in enumerate(cols)), np.zeros(n_c)))
        off += n_c * len(cols)
    gt = np.empty(plan.rdest.size)
    gt[plan.rdest] = np.concatenate(vals)
    for e, g in enumerate(plan.rgrp):
        gt[g] = min(gt[g], gt[n_rows + e])
    return gt[:n_rows]


@pytest.mark.parametrize("design", ["tight", "preview-soft"])
def test_right_hand_side_plan_matches_reference(design):
    """The class-wise layout of the generated right-hand sides against the reference's own
    OnlineQP.rhs (scaled by the row scaling d), on random states and inputs."""
    from lagmpc.codegen._rhs_plan import rhs_plan
    from lagmpc.control.compiled import kernel_data

    mpc = (build(load_scenario("fast-circle"))[0] if design == "tight"
           else _toy(True, soft=True)[1])
    qp = mpc.qp
    plan = rhs_plan(kernel_data(qp), qp.n_rows)
    assert sum(n for _, n in plan.classes) == plan.rdest.size
    assert np.array_equal(np.sort(plan.rdest), np.arange(plan.rdest.size))
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, x_prev = rng.normal(size=qp.n), rng.normal(size=qp.n)
        u_prev = rng.uniform(-0.1, 0.1, size=qp.n_u)
        want = qp.rhs(u_prev, x, x_prev) * qp.data.d
        p = np.concatenate([[1.0], u_prev, x, x - x_prev])
        got = _plan_rhs(plan, qp.n_rows, p)
        assert np.allclose(got, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
        assert np.abs(want).max() <= plan.tmax @ np.abs(p)  # the tolerance's scale bounds it


def test_paper_helix_unconstrained_path(cache, paper_states):
    worst, counts = _replay(load_scenario("paper-helix"), *paper_states, cache)
    assert worst < DU_TOL
    assert counts["constrained"] == 0


_SLOW = pytest.mark.slow


@pytest.mark.parametrize("settings", [
    [],  # active-set primary (the scenario's own)
    pytest.param(["controller.solver='hildreth'"], marks=_SLOW),
    *(pytest.param(["controller.solver='hildreth'", "controller.max_sweeps=1",
                    f"controller.on_failure='{p}'"], marks=_SLOW)
      for p in ("active-set", "hold", "clip", "raise")),
    pytest.param(["controller.on_failure='hold'", "controller.preview=true"], marks=_SLOW),
], ids=["active-set", "hildreth", "sweeps1-active-set", "sweeps1-hold", "sweeps1-clip",
        "sweeps1-raise", "preview"])
def test_tight_states_with_active_constraints_and_fallbacks(cache, tight_states, settings):
    X, R = tight_states
    cfg = load_scenario("fast-circle", settings=TIGHT + settings)
    if cfg["controller"]["preview"]:  # its own closed loop: the windows r(k+1..k+Np)
        X, R = _record(cfg)
    raising = "controller.on_failure='raise'" in settings
    worst, counts = _replay(cfg, X, R, cache, expect_raise=raising)
    assert worst < DU_TOL
    assert counts["constrained"] >= 40
    if "controller.max_sweeps=1" in settings and not raising:
        assert counts["fallback"] >= 20  # one sweep rarely converges: the policy acts


@pytest.mark.parametrize("soft", [True, False], ids=["soft", "hard"])
def test_preview_toy_closed_loop(cache, soft):
    plant, ref = _toy(True, soft)
    c = CController(_toy(True, soft)[1], cache_dir=cache)
    x = np.zeros(2)
    t = 0.1 * np.arange(240)
    rr = (t >= 2.0).astype(float)[:, None]
    active = 0
    for k in range(200):
        a = ref.step(x, rr[k + 1:k + 41])
        b = c.step(x, rr[k + 1:k + 41])
        assert np.abs(a.du - b.du).max() < DU_TOL, k
        assert np.abs(a.slack - b.slack).max(initial=0.0) < 1e-6, k
        active += a.n_active > 0
        x = plant.A @ x + plant.B @ a.u
    assert active > 10
    assert abs(x[0] - 1.0) < 1e-2


def test_closed_loop_reproduces_python_trajectory(cache):
    cfg = load_scenario("fast-circle", settings=TIGHT)
    py = run(cfg).result
    mpc, plant, traj, _ = build(cfg)
    res = simulate(CController(mpc, cache_dir=cache), plant, traj.outputs,
                   duration=cfg["duration"])
    assert res.states.shape == py.states.shape
    assert np.abs(res.states - py.states).max() < 1e-9
    assert np.abs(res.inputs - py.inputs).max() < 1e-9


def test_single_precision_flies_paper_circle(cache):
    cfg = load_scenario("paper-circle", settings=["duration=30.0"])
    out = {}
    for prec in ("double", "single"):
        mpc, plant, traj, _ = build(cfg)
        ctrl = mpc if prec == "double" else CController(mpc, precision="single",
                                                        cache_dir=cache)
        res = simulate(ctrl, plant, traj.outputs, duration=cfg["duration"])
        assert res.success
        m = compute_metrics(res, scenario_input_bounds(cfg), channels=TRACKED,
                            transient=cfg["metrics"]["transient"])
        out[prec] = (np.asarray(m.rmse), res.inputs)
    (rd, ud), (rs, us) = out["double"], out["single"]
    du_gap = float(np.abs(np.diff(ud, axis=0) - np.diff(us, axis=0)).max())
    print(f"single vs double: RMSE {rs} vs {rd}, largest du difference {du_gap:.3g}")
    assert np.all(np.abs(rs - rd) <= 0.01 * rd)


@pytest.mark.parametrize(("macro", "value"), [
    ("DA_MAX_ITER", "1"),  # the warm-started solver gives up: Goldfarb-Idnani finishes
    ("DA_REFACTOR_EVERY", "0"),  # the working set's factor rebuilt at every solve
], ids=["gi-fallback", "refactor"])
def test_warm_solver_paths_match(cache, tight_states, macro, value):
    """The fallback to Goldfarb-Idnani (and the refactorisation of its active set for the
    next step) and the periodic refactorisation, forced by a patched constant: the step
    still equals the reference."""
    X, R = tight_states
    cfg = load_scenario("fast-circle", settings=TIGHT)
    code = generate(build(cfg)[0], cache / f"patched-{macro}", precision="double")
    src = code.files["source"]
    text = src.read_text("utf-8")
    line = next(t for t in text.splitlines() if t.startswith(f"#define {macro} "))
    src.write_text(text.replace(line, f"#define {macro} {value}"), "utf-8")
    lib = build_shared(code)
    ref, c = build(cfg)[0], CController(build(cfg)[0], library=lib)
    worst, gi_ran = 0.0, 0
    for k in range(X.shape[0]):
        a, b = ref.step(X[k], R[k]), c.step(X[k], R[k])
        worst = max(worst, float(np.abs(a.du - b.du).max()))
        assert (a.fallback, a.n_active, a.status) == (b.fallback, b.n_active, b.status), k
        gi_ran += b.iterations > 1
    assert worst < DU_TOL
    if macro == "DA_MAX_ITER":
        assert gi_ran >= 10  # (19 on this sequence)


def test_dependent_rows_and_infeasible_steps_match(cache):
    """Two Laguerre coefficients and rows at 12 instants: the warm-started solver meets
    dependent active rows (pure dual steps along the null vector) and, after a kick outside
    the hard velocity bound, infeasible QPs (Farkas direction; GI agrees; hold)."""
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)

    def mpc():
        return LaguerreMPC(
            plant, a=0.3, N=2, Np=40, R=0.05, constraint_instants=12,
            input_bounds=InputBounds(u_min=-0.5, u_max=0.5, du_min=-0.1, du_max=0.1),
            state_bounds=[StateBound(G=[[0.0, 1.0]], lower=-0.3, upper=0.3, soft=False)])

    ref, c = mpc(), CController(mpc(), cache_dir=cache)
    assert c.warm_dual_active_set
    x, seen = np.zeros(2), set()
    for k in range(200):
        r = np.array([3.0 if (k // 50) % 2 == 0 else -3.0])
        if k == 120:
            x = np.array([0.0, 0.8])
        a, b = ref.step(x, r), c.step(x, r)
        assert np.abs(a.du - b.du).max() < DU_TOL, k
        assert (a.status, a.fallback, a.n_active) == (b.status, b.fallback, b.n_active), k
        seen.add((a.status.value, a.n_active))
        x = plant.A @ x + plant.B @ a.u
    assert ("infeasible", 0) in seen
    assert max(n for _, n in seen) >= 2


def test_single_precision_with_gram_flies_fast_circle(cache):
    """Single precision with the Gram stored: the warm-started dual active-set method with
    its float tolerances flies the tight case within the bounds and close to double."""
    cfg = load_scenario("fast-circle", settings=TIGHT)
    py = run(cfg).result
    mpc, plant, traj, _ = build(cfg)
    c = CController(mpc, precision="single", store_gram=True, cache_dir=cache)
    assert c.warm_dual_active_set
    res = simulate(c, plant, traj.outputs, duration=cfg["duration"])
    assert res.success
    m = compute_metrics(res, scenario_input_bounds(cfg), channels=TRACKED,
                        transient=cfg["metrics"]["transient"])
    assert m.max_violation <= 1e-6
    du_gap = float(np.abs(np.diff(res.inputs, axis=0) - np.diff(py.inputs, axis=0)).max())
    print(f"single (Gram stored) vs double: largest du difference {du_gap:.3g}")
    assert du_gap < 1e-2


@pytest.mark.parametrize(("precision", "store_gram"), [
    ("double", None), pytest.param("single", None, marks=pytest.mark.slow),
    pytest.param("single", True, marks=pytest.mark.slow)],
    ids=["double", "single", "single-gram"])
def test_sanitizers_replay_tight_sequence(cache, tight_states, precision, store_gram):
    X, R = tight_states
    cfg = load_scenario("fast-circle", settings=TIGHT)
    mpc = build(cfg)[0]
    code = generate(mpc, cache / f"asan-{precision}-{store_gram}", precision=precision,
                    store_gram=store_gram)
    write_states(code.out_dir / "states.bin", X, R)
    exe = build_executable(code, "bench", out=code.out_dir / "bench_asan", flags=(
        "-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-omit-frame-pointer",
        "-fno-sanitize-recover=all"))
    proc = subprocess.run([str(exe), "states.bin", "2", "out.bin"], cwd=code.out_dir,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    m = mpc.plant.n_inputs
    rec = np.fromfile(code.out_dir / "out.bin", dtype=np.uint8).reshape(X.shape[0], -1)
    du = rec[:, 8 * m:16 * m].copy().view(np.float64)
    ref = build(cfg)[0]
    code_ok = rec[:, 16 * m:16 * m + 4].copy().view(np.int32)
    assert (code_ok == 0).all()
    if precision == "double":  # (float rounding changes active sets here; see the README)
        gaps = [np.abs(ref.step(X[k], R[k]).du - du[k]).max() for k in range(X.shape[0])]
        assert max(gaps) < DU_TOL


def test_rejects_bad_arguments(cache):
    mpc = _toy(False, True)[1]
    with pytest.raises(ValueError, match="precision"):
        generate(mpc, cache / "bad", precision="half")
    with pytest.raises(ValueError, match="prefix"):
        generate(mpc, cache / "bad", prefix="1abc")
    with pytest.raises(TypeError, match="controller"):
        generate(object(), cache / "bad")
    c = CController(mpc, cache_dir=cache)
    with pytest.raises(ValueError, match="shape"):
        c.step(np.zeros(3), np.zeros(1))
    with pytest.raises(ValueError, match="NaN"):
        c.step(np.array([np.nan, 0.0]), np.zeros(1))
    with pytest.raises(ValueError, match="u_prev"):
        c.reset(u_prev=[2.0])


def test_cli_codegen_and_backend_c(cache, capsys):
    from lagmpc_quadrotor.cli import main

    out = cache / "cli"
    assert main(["codegen", "paper-circle", "--out", str(out), "--precision", "single",
                 "--prefix", "quad"]) == 0
    printed = capsys.readouterr().out
    assert "KiB" in printed
    assert {p.name for p in out.iterdir()} >= {"quad.h", "quad.c", "quad_data.c", "README.md",
                                               "main.c", "bench_main.c"}
    assert main(["codegen", "--out", str(out)]) != 0  # neither a scenario nor a file
    cfg = load_scenario("paper-circle", settings=["controller.backend='c'", "duration=1.0"])
    ctrl = build(cfg)[0]
    assert isinstance(ctrl, CController)
    assert run(cfg).result.success


def test_state_round_trip_matches_reference(cache, tight_states):
    """get_state/set_state in the reference's units: the C step continues a reference run."""
    X, R = tight_states
    cfg = load_scenario("fast-circle", settings=[*TIGHT, "controller.solver='hildreth'"])
    ref, c = build(cfg)[0], CController(build(cfg)[0], cache_dir=cache)
    for k in range(20):
        ref.step(X[k], R[k])
    c.set_state(ref.get_state())
    back = c.get_state()
    want = ref.get_state()
    assert np.allclose(back.multipliers, want.multipliers, rtol=1e-12, atol=0)
    assert np.array_equal(back.u_prev, want.u_prev)
    for k in range(20, 40):
        assert np.abs(ref.step(X[k], R[k]).du - c.step(X[k], R[k]).du).max() < DU_TOL, k


@pytest.mark.parametrize("policy", ["active-set", "clip"])
def test_without_stored_gram_matches(cache, tight_states, policy):
    """The small-memory variant (Gram products recomputed from the rows, primal Hildreth)."""
    X, R = tight_states
    cfg = load_scenario("fast-circle", settings=[
        *TIGHT, "controller.solver='hildreth'", "controller.max_sweeps=3",
        f"controller.on_failure='{policy}'"])
    worst, counts = _replay(cfg, X[:40], R[:40], cache, store_gram=False)
    assert worst < DU_TOL
    assert counts["fallback"] >= 10


def test_unconstrained_design(cache):
    plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
    kw = {"a": 0.6, "N": 4, "Np": 30, "R": 0.1}
    ref, c = LaguerreMPC(plant, **kw), CController(LaguerreMPC(plant, **kw), cache_dir=cache)
    x = np.zeros(2)
    for _ in range(30):
        a, b = ref.step(x, np.array([1.0])), c.step(x, np.array([1.0]))
        assert np.abs(a.du - b.du).max() < DU_TOL
        x = plant.A @ x + plant.B @ a.u


@pytest.mark.parametrize("case", ["tight", "unconstrained"])
def test_finite_state_that_overflows_the_qp_is_refused_by_every_backend(cache, case):
    # x = 1e308 is finite but overflows the linear term (the reference's w, the kernels'
    # unconstrained point z0 and slacks). Oracle: the reference step, which refuses it before
    # touching its memory; every backend must refuse it too, and the next ordinary step must
    # equal the reference's (nothing was applied, nothing advanced). Before the fix the
    # compiled and the C steps took their fast path on a NaN slack and returned u = NaN.
    if case == "tight":
        mpc = build(load_scenario("fast-circle", settings=TIGHT))[0]
        x, r = np.zeros(12), np.array([1.5, 0.0, 1.0, 0.0])
        big = x.copy()
        big[1] = 1e308
    else:
        plant = DiscreteModel.from_continuous([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], dt=0.1)
        mpc = LaguerreMPC(plant, a=0.6, N=4, Np=30, R=0.1)
        x, r, big = np.zeros(2), np.array([1.0]), np.array([1e308, 0.0])
    backends = [("reference", mpc), ("c", CController(mpc, cache_dir=cache))]
    if HAVE_NUMBA:
        backends.append(("compiled", CompiledMPC(mpc)))
    outs = {}
    for name, ctrl in backends:
        ctrl.reset()
        first = ctrl.step(x, r)
        with pytest.raises(ValueError, match="overflows the QP"):
            ctrl.step(big, r)
        after = ctrl.step(x + 1e-3, r)
        assert np.isfinite(after.u).all(), name
        outs[name] = (first.u, after.u)
    for name, (u0, u1) in outs.items():
        assert np.abs(u0 - outs["reference"][0]).max() < DU_TOL, name
        assert np.abs(u1 - outs["reference"][1]).max() < DU_TOL, name


def test_fast_math_build_is_refused(cache):
    # the step tests for NaN and infinities; -ffast-math would compile those tests away
    mpc = _toy(False, True)[1]
    code = generate(mpc, cache / "fastmath")
    cc = find_compiler()
    proc = subprocess.run([cc, "-std=c99", "-O2", "-ffast-math", "-c", str(code.files["source"]),
                           "-o", str(cache / "fastmath" / "x.o")], capture_output=True, text=True)
    assert proc.returncode != 0 and "fast-math" in proc.stderr

"""Side-by-side benchmark of the online step against the QP solvers users would pick instead.

All solvers run in one process, interleaved step by step, on the *same* sequence of QPs: the
states, previous inputs and references recorded from one closed loop of our controller. Each
timed call goes from the state to ``Delta u``: forming the linear term and the bounds with
numpy is included for the peers, as our step includes it. Errors are ``max |eta - eta*|``
against the exact solution of our exact solver (Goldfarb-Idnani on the accurately factored,
whitened QP).

Each step's time is the best of three calls on the same QP (stateful controllers restored in
between), so that a solver does not pay for the cache the previous one evicted.

Peers are optional (``pip install 'lagmpc[bench]'``); missing ones are reported as skipped.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from lagmpc import ClassicalMPC, Fallback, LaguerreMPC, SolverSettings
from lagmpc.quadrotor import input_bounds
from lagmpc.quadrotor.scenarios import build, load_scenario, run

__all__ = ["run_bench"]


@dataclass
class _Recorded:
    X: np.ndarray  # states x(k), (K, n)
    Xp: np.ndarray  # x(k-1) (x(0) at k = 0)
    Up: np.ndarray  # u(k-1)
    R: np.ndarray  # r(k), (K, q)


def _record(cfg: dict[str, Any]) -> _Recorded:
    res = run(cfg).result
    X = res.states[:-1]
    Xp = np.vstack([X[:1], X[:-1]])
    Up = np.vstack([res.u_prev0[None, :], res.inputs[:-1]])
    return _Recorded(np.ascontiguousarray(X), Xp, Up, np.ascontiguousarray(res.reference[:-1]))


def _qp_data(mpc: LaguerreMPC, rec: _Recorded, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Whitened linear term ``w`` and right-hand side ``gamma`` of step ``k`` (numpy)."""
    qp = mpc.qp
    x, xp = rec.X[k], rec.Xp[k]
    w = qp.linear_term(qp.feedback_state(x, xp, rec.R[k]), rec.R[k])
    return w, qp.rhs(rec.Up[k], x, xp)


def _peer_solvers(mpc: LaguerreMPC, rec: _Recorded) -> dict[str, Callable[[int], np.ndarray]]:
    """Closures ``k -> eta`` for the peer QP solvers, each set up once."""
    qp = mpc.qp
    E, M = qp.factor.T @ qp.factor, mpc.constraints.M
    n_eta = mpc.n_params
    Psi = mpc.prediction.Psi
    F_s = np.asarray(qp.constraints.slack_linear)
    out: dict[str, Callable[[int], np.ndarray]] = {}

    def linear(k: int) -> tuple[np.ndarray, np.ndarray]:
        x, xp = rec.X[k], rec.Xp[k]
        xa = qp.feedback_state(x, xp, rec.R[k])
        F = np.concatenate([2.0 * (Psi @ xa), F_s])
        return F, qp.rhs(rec.Up[k], x, xp)

    try:
        import daqp

        model = daqp.Model()
        F0, g0 = linear(0)
        model.setup(np.array(E, order="C"), F0, np.array(M, order="C"), g0,
                    np.full(g0.size, -1e30))

        def solve_daqp(k: int) -> np.ndarray:
            solve_daqp.failed = False  # type: ignore[attr-defined]
            F, gamma = linear(k)
            model.update(f=F, bupper=gamma)
            x, _, flag, info = model.solve()
            solve_daqp.iters.append(info["iterations"])  # type: ignore[attr-defined]
            if flag != 1:
                solve_daqp.failed = True  # type: ignore[attr-defined]
            return np.asarray(x)[:n_eta]

        solve_daqp.iters = []  # type: ignore[attr-defined]
        solve_daqp.failed = False  # type: ignore[attr-defined]
        out["daqp"] = solve_daqp

        # The same QP handed to DAQP in our whitened variables xi = R z (identity Hessian,
        # unit rows): what DAQP can do given our accurate factorisation.
        data = qp.data
        wmodel = daqp.Model()
        n_z = data.n
        w0, gw0 = _qp_data(mpc, rec, 0)
        wmodel.setup(np.eye(n_z), w0, np.array(data.G, order="C"), gw0 * data.d,
                     np.full(gw0.size, -1e30))
        R_f = data.R

        def solve_daqp_w(k: int) -> np.ndarray:
            solve_daqp_w.failed = False  # type: ignore[attr-defined]
            w, gamma = _qp_data(mpc, rec, k)
            wmodel.update(f=w, bupper=gamma * data.d)
            xi, _, flag, info = wmodel.solve()
            solve_daqp_w.iters.append(info["iterations"])  # type: ignore[attr-defined]
            if flag != 1:
                solve_daqp_w.failed = True  # type: ignore[attr-defined]
            return scipy.linalg.solve_triangular(R_f, np.asarray(xi))[:n_eta]

        solve_daqp_w.iters = []  # type: ignore[attr-defined]
        solve_daqp_w.failed = False  # type: ignore[attr-defined]
        out["daqp-whitened"] = solve_daqp_w
    except ImportError:
        pass
    try:
        import quadprog

        R_inv = qp.data.R_inv  # accurate factor: quadprog's 'factorized' form
        MT = np.ascontiguousarray(-M.T)

        def solve_quadprog(k: int) -> np.ndarray:
            solve_quadprog.failed = False  # type: ignore[attr-defined]
            F, gamma = linear(k)
            try:
                sol = quadprog.solve_qp(R_inv, -F, MT, -gamma, 0, True)
            except ValueError:  # quadprog reports "constraints are inconsistent"
                solve_quadprog.failed = True  # type: ignore[attr-defined]
                return np.full(n_eta, np.nan)
            solve_quadprog.iters.append(sol[3][0])  # type: ignore[attr-defined]
            return sol[0][:n_eta]

        solve_quadprog.iters = []  # type: ignore[attr-defined]
        solve_quadprog.failed = False  # type: ignore[attr-defined]
        out["quadprog"] = solve_quadprog
    except ImportError:
        pass
    try:
        import osqp

        solver = osqp.OSQP()
        F0, g0 = linear(0)
        solver.setup(P=scipy.sparse.triu(scipy.sparse.csc_matrix(E), format="csc"), q=F0,
                     A=scipy.sparse.csc_matrix(M), l=np.full(g0.size, -np.inf), u=g0,
                     verbose=False, warm_starting=True)

        def solve_osqp(k: int) -> np.ndarray:
            solve_osqp.failed = False  # type: ignore[attr-defined]
            F, gamma = linear(k)
            solver.update(q=F, u=gamma)
            res = solver.solve(raise_error=False)
            solve_osqp.iters.append(res.info.iter)  # type: ignore[attr-defined]
            if res.info.status_val not in (1, 2):  # solved, solved inaccurate
                solve_osqp.failed = True  # type: ignore[attr-defined]
            return np.asarray(res.x)[:n_eta]

        solve_osqp.iters = []  # type: ignore[attr-defined]
        solve_osqp.failed = False  # type: ignore[attr-defined]
        out["osqp"] = solve_osqp
    except ImportError:
        pass
    return out


def _stats(times: list[float], errs: list[float], iters: list[float],
           failures: int) -> dict[str, float]:
    t = np.asarray(times) * 1e6
    return {"median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
            "p99_us": float(np.percentile(t, 99)),
            "max_abs_err": float(np.max(errs)) if errs else float("nan"),  # successful steps
            "iterations": float(np.mean(iters)) if iters else float("nan"),
            "failures": int(failures)}


def bench_case(cfg: dict[str, Any], *, steps: int | None, classical: bool,
               progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Benchmark one configuration; returns ``{SOLVER: stats, "_info": {...}}``."""
    from lagmpc import CompiledMPC

    rec_cfg = dict(cfg)
    rec = _record(rec_cfg)
    K = rec.X.shape[0] if steps is None else min(steps, rec.X.shape[0])
    mk = lambda: build(cfg)[0]  # noqa: E731
    ours = CompiledMPC(mk())
    ref = mk()
    exact_mpc = mk()
    peers = _peer_solvers(exact_mpc, rec)
    exact = exact_mpc.qp.active_set
    solvers: dict[str, Callable[[int], np.ndarray]] = {}
    n_eta = exact_mpc.n_params

    its_ours: list[float] = []
    fails_ours = 0

    def s_ours(k: int) -> np.ndarray:
        ours.step_u(rec.X[k], rec.R[k])
        return ours.last_eta

    def s_ref(k: int) -> np.ndarray:
        return ref.step(rec.X[k], rec.R[k]).eta

    solvers["lagmpc"] = s_ours
    solvers["lagmpc-reference"] = s_ref
    solvers.update(peers)
    if classical:
        c = cfg["controller"]
        params = build(cfg)[3]
        cls = ClassicalMPC(exact_mpc.plant, Nc=int(c["Np"]), Np=int(c["Np"]),
                           R=c["r_u"], input_bounds=input_bounds(params),
                           constraint_instants=int(c["constraint_instants"]),
                           Q=np.diag(np.asarray(c["output_weights"], dtype=float)),
                           solver=SolverSettings(method="active-set"))
        cls_fast = CompiledMPC(cls)

        def s_cls(k: int) -> np.ndarray:
            cls_fast.step_u(rec.X[k], rec.R[k])
            return np.full(n_eta, np.nan)  # a different decision vector: no error reported

        solvers["classical-full"] = s_cls
    # warm up (compilation) outside the timed loop, then reset memories
    for s in solvers.values():
        s(0)
    ours.reset()
    ref.reset()
    if classical:
        cls_fast.reset()
    times = {name: [] for name in solvers}
    failures = dict.fromkeys(solvers, 0)
    stateful: dict[str, Any] = {"lagmpc": ours, "lagmpc-reference": ref}
    if classical:
        stateful["classical-full"] = cls_fast
    errs = {name: [] for name in solvers}
    active = 0
    lam = None
    # rows other than the slacks' own s >= 0 rows (those are active whenever s = 0)
    real = ~exact_mpc.constraints.slack_rows
    for k in range(K):
        w, gamma = _qp_data(exact_mpc, rec, k)
        star = exact.solve(None, gamma, w=w, warm_start=lam)
        lam = star.multipliers
        eta_star = star.x[:n_eta]
        active += bool(np.any(star.multipliers[real] > 0))
        for name, s in solvers.items():
            # best of REPEATS calls on the same QP (the first one can pay for a cache that
            # the previous solver evicted); stateful controllers are restored in between
            snap = _snapshot(name, stateful)
            best = np.inf
            for _ in range(REPEATS):
                _restore(name, stateful, snap)
                t0 = time.perf_counter()
                eta = s(k)
                best = min(best, time.perf_counter() - t0)
            times[name].append(best)
            if getattr(s, "failed", False):
                failures[name] += 1
                continue
            if name == "lagmpc":
                its_ours.append(float(ours.last_iterations))
                fails_ours += ours.last_fallback is not Fallback.NONE
            if not np.isnan(eta).any():
                errs[name].append(float(np.max(np.abs(eta - eta_star))))
    out: dict[str, Any] = {}
    for name in solvers:
        iters = list(getattr(solvers[name], "iters", []))
        fails = failures[name]
        if name == "lagmpc":
            iters, fails = its_ours, fails_ours
        out[name] = _stats(times[name], errs[name], iters, fails)
    out["_info"] = {"steps": K, "active_share": active / K, "n_params": n_eta,
                    "n_rows": exact_mpc.constraints.n_rows}
    return out


REPEATS = 3


def _snapshot(name: str, stateful: dict[str, Any]) -> Any:
    obj = stateful.get(name)
    return None if obj is None else obj.get_state()


def _restore(name: str, stateful: dict[str, Any], snap: Any) -> None:
    obj = stateful.get(name)
    if obj is not None:
        obj.set_state(snap)


def machine_info() -> dict[str, Any]:
    """What the benchmark ran on."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numpy

    info: dict[str, Any] = {"cpu": cpu, "cores": os.cpu_count(),
                            "python": platform.python_version(), "numpy": numpy.__version__,
                            "platform": platform.platform()}
    for mod in ("numba", "daqp", "quadprog", "osqp"):
        try:
            m = __import__(mod)
            info[mod] = getattr(m, "__version__", "installed")
        except ImportError:
            info[mod] = None
    return info


CASES: dict[str, tuple[str, list[str]]] = {
    "paper": ("paper-helix", []),
    "tight": ("fast-circle", ["controller.solver='active-set'"]),
    "long-200": ("paper-helix", ["controller.Np=200"]),
    "long-500": ("paper-helix", ["controller.Np=500"]),
}
"""Benchmark cases: scenario and settings. ``tight`` is the 1.2 m/s circle with the paper's
design and its 15 degree soft tilt limit (without it the nonlinear vehicle flips within half
a second, see ``lagmpc report``)."""


def run_bench(*, quick: bool = False, cases: tuple[str, ...] | None = None,
              progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the benchmark cases; ``quick`` uses fewer steps and skips the 500 horizon."""
    names = cases or tuple(CASES)
    if quick:
        names = tuple(n for n in names if n != "long-500")
    out: dict[str, Any] = {"cases": {}, "case_info": {}, "machine": machine_info()}
    for name in names:
        scenario, sets = CASES[name]
        if progress is not None:
            progress(f"bench case {name} ({scenario} {' '.join(sets)})")
        plant = () if any(x.startswith("plant=") for x in sets) else ("plant='nonlinear'",)
        cfg = load_scenario(scenario, settings=(*plant, *sets))
        steps = 100 if quick else 300
        res = bench_case(cfg, steps=steps, classical=name == "paper", progress=progress)
        out["case_info"][name] = res.pop("_info")
        out["cases"][name] = res
    out["scaling"] = scaling(quick=quick, progress=progress)
    return out


def scaling(*, quick: bool = False, progress: Callable[[str], None] | None = None
            ) -> dict[str, Any]:
    """Offline design time against Np and N; step time against constraint instants;
    closed-loop throughput on the nonlinear plant."""
    from lagmpc import CompiledMPC

    cfg = load_scenario("paper-helix")
    mpc0, plant, traj, params = build(cfg)
    model = mpc0.plant
    res: dict[str, Any] = {"design_vs_Np": [], "design_vs_N": [], "step_vs_instants": []}
    nps = (50, 100, 200, 500) if quick else (50, 100, 200, 500, 1000)
    for Np in nps:
        t0 = time.perf_counter()
        LaguerreMPC(model, a=0.5, N=10, Np=Np, R=0.1, input_bounds=input_bounds(params),
                    constraint_instants=10)
        res["design_vs_Np"].append({"Np": Np, "seconds": time.perf_counter() - t0})
    for N in (2, 5, 10, 20):
        t0 = time.perf_counter()
        LaguerreMPC(model, a=0.5, N=N, Np=100, R=0.1, input_bounds=input_bounds(params),
                    constraint_instants=10)
        res["design_vs_N"].append({"N": N, "seconds": time.perf_counter() - t0})
    rec = _record(cfg)
    for nc in (1, 5, 10, 20, 50):
        mpc = LaguerreMPC(model, a=0.5, N=10, Np=100, R=0.1,
                          input_bounds=input_bounds(params), constraint_instants=nc)
        f = CompiledMPC(mpc)
        f.step_u(rec.X[0], rec.R[0])
        f.reset()
        ts = []
        for k in range(rec.X.shape[0]):
            t0 = time.perf_counter()
            f.step_u(rec.X[k], rec.R[k])
            ts.append(time.perf_counter() - t0)
        res["step_vs_instants"].append({"instants": nc, "rows": mpc.constraints.n_rows,
                                        "median_us": float(np.median(ts) * 1e6)})
    # closed-loop throughput: 100 s paper helix, nonlinear plant, compiled controller
    from lagmpc.sim.simulate import simulate

    mpc, plant, traj, _ = build(cfg)
    fast = CompiledMPC(mpc)
    simulate(fast, plant, traj.outputs, duration=1.0)  # compile
    plant.reset()
    fast.reset()
    t0 = time.perf_counter()
    r = simulate(fast, plant, traj.outputs, duration=cfg["duration"])
    wall = time.perf_counter() - t0
    res["closed_loop"] = {"scenario": "paper-helix", "plant": "nonlinear",
                          "duration_s": cfg["duration"], "steps": r.n_steps,
                          "wall_s": wall, "steps_per_s": r.n_steps / wall}
    return res


def bench_markdown(data: dict[str, Any]) -> str:
    """The benchmark as markdown tables."""
    lines = []
    order = ("lagmpc", "lagmpc-reference", "daqp", "daqp-whitened", "quadprog", "osqp",
             "classical-full")
    for case, sol in data["cases"].items():
        info = data["case_info"][case]
        lines.append(f"**{case}** — {info['steps']} steps, {info['n_params']} parameters, "
                     f"{info['n_rows']} constraint rows, active on {info['active_share']:.0%}"
                     " of the steps")
        lines.append("")
        lines.append("| solver | median µs | p90 µs | p99 µs | vs lagmpc | mean iterations "
                     "| max abs(η − η*) | failed steps |")
        lines.append("|---|---|---|---|---|---|---|---|")
        base = sol["lagmpc"]["median_us"]
        for name in order:
            if name not in sol:
                why = ("not run for this case" if name == "classical-full"
                       else "skipped (not installed)")
                lines.append(f"| {name} | {why} | | | | | | |")
                continue
            s = sol[name]
            err = "–" if np.isnan(s["max_abs_err"]) else f"{s['max_abs_err']:.1e}"
            it = "–" if np.isnan(s["iterations"]) else f"{s['iterations']:.1f}"
            lines.append(f"| {name} | {s['median_us']:.1f} | {s['p90_us']:.1f} "
                         f"| {s['p99_us']:.1f} | {s['median_us'] / base:.2f}× | {it} | {err} "
                         f"| {s['failures']} |")
        lines.append("")
    sc = data.get("scaling")
    if sc:
        cl = sc["closed_loop"]
        lines.append(f"Closed loop, {cl['scenario']} on the {cl['plant']} plant, "
                     f"{cl['duration_s']:.0f} s simulated: {cl['wall_s']:.3f} s wall "
                     f"({cl['steps_per_s']:.0f} steps/s).")
        lines.append("")
        lines.append("| Np | design s |  | N | design s |  | constraint instants | rows "
                     "| step median µs |")
        lines.append("|---|---|---|---|---|---|---|---|---|")
        def cell(items: list[dict[str, Any]], i: int, key: str, fmt: str) -> str:
            return format(items[i][key], fmt) if i < len(items) else ""

        a, b, c = sc["design_vs_Np"], sc["design_vs_N"], sc["step_vs_instants"]
        for i in range(max(len(a), len(b), len(c))):
            lines.append(
                f"| {cell(a, i, 'Np', 'd')} | {cell(a, i, 'seconds', '.3f')} |  "
                f"| {cell(b, i, 'N', 'd')} | {cell(b, i, 'seconds', '.3f')} |  "
                f"| {cell(c, i, 'instants', 'd')} | {cell(c, i, 'rows', 'd')} "
                f"| {cell(c, i, 'median_us', '.1f')} |")
        lines.append("")
    m = data["machine"]
    lines.append(f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
                 f"numpy {m['numpy']}, numba {m['numba']}, daqp {m['daqp']}, "
                 f"quadprog {m['quadprog']}, osqp {m['osqp']}.")
    return "\n".join(lines) + "\n"


def plot_scaling(data: dict[str, Any]) -> Any:
    """Design time against Np and step time against constraint rows (figure)."""
    from lagmpc.quadrotor.plotting import _plt

    plt = _plt()
    sc = data["scaling"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    nps = [d["Np"] for d in sc["design_vs_Np"]]
    axes[0].loglog(nps, [d["seconds"] for d in sc["design_vs_Np"]], "o-", label="measured")
    t1 = sc["design_vs_Np"][0]["seconds"]
    axes[0].loglog(nps, [t1 * n / nps[0] for n in nps], "k--", lw=0.8, label="linear in Np")
    axes[0].set_xlabel("prediction horizon Np")
    axes[0].set_ylabel("offline design time [s]")
    axes[0].legend()
    axes[0].grid(alpha=0.3, which="both")
    rows = [d["rows"] for d in sc["step_vs_instants"]]
    axes[1].plot(rows, [d["median_us"] for d in sc["step_vs_instants"]], "o-")
    axes[1].set_xlabel("constraint rows (instants × 4 inputs × bounds, merged)")
    axes[1].set_ylabel("online step, median [µs]")
    axes[1].set_title("paper-helix states, constraints inactive")
    axes[1].grid(alpha=0.3)
    fig.tight_layout()
    return fig

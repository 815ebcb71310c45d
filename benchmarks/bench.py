"""Side-by-side benchmark of the online step against the QP solvers users would pick instead.

All solvers run in one process on the *same* sequence of QPs: the states, previous states,
previous inputs and references recorded from one closed loop of the reference controller.
Each step, every solver is called once, in a fresh random order (no solver is timed on a QP
it has just solved, and none always runs after the same neighbour). Each timed call goes from
the recorded state to ``eta``: our compiled step does everything in one call; the peers get
the same precomputed linear maps, folded into two matrix-vector products into preallocated
arrays (:mod:`peers`), so their glue is as lean as ours. Each peer's own reported solve time
is listed beside its wall time. Errors are ``max |eta - eta*|`` against the exact solution
of our active-set solver (Goldfarb-Idnani on the accurately factored, whitened QP).

Peers are optional (``pip install -e '.[bench]'``); missing ones are reported as skipped.
TinyMPC is not run: its Python package pins scipy < 1.12 (see REFERENCES), which would
downgrade this environment, and it has no input-rate or soft constraints.
"""

from __future__ import annotations

import copy
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lagmpc import CompiledMPC, LaguerreMPC
from lagmpc_quadrotor import input_bounds
from lagmpc_quadrotor.scenarios import build, load_scenario, run

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers import classical_daqp, peer_solvers

__all__ = ["run_bench"]

REFERENCE = "controller.backend='reference'"
"""The cases are built as reference controllers (``build(cfg)[0]`` is a LaguerreMPC; the
compiled and C steps are made from it here): the scenario default is the compiled step."""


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
    return _Recorded(np.ascontiguousarray(X), np.ascontiguousarray(Xp),
                     np.ascontiguousarray(Up), np.ascontiguousarray(res.reference[:-1]))


def _stats(times: list[float], errs: list[float], iters: list[float], internal: list[float],
           failures: int) -> dict[str, float | None]:
    t = np.asarray(times) * 1e6
    return {"median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
            "p99_us": float(np.percentile(t, 99)),
            "internal_median_us": float(np.median(internal) * 1e6) if internal else None,
            "max_abs_err": float(np.max(errs)) if errs else None,  # successful steps
            "iterations": float(np.mean(iters)) if iters else None,
            "failures": int(failures)}


BLOCK = 50
"""Steps per warm block."""


def _ours(cfg: dict[str, Any], rec: _Recorded) -> tuple[dict[str, Any], list[Any]]:
    """Our compiled step (lean and validated) and the reference step, with their objects."""
    lean, checked, ref = CompiledMPC(build(cfg)[0]), CompiledMPC(build(cfg)[0]), build(cfg)[0]

    def step_u(k: int) -> np.ndarray:
        lean.step_u(rec.X[k], rec.R[k])
        step_u.iters.append(lean.last_iterations)  # type: ignore[attr-defined]
        return lean.last_eta

    def step(k: int) -> np.ndarray:
        res = checked.step(rec.X[k], rec.R[k])
        step.iters.append(res.iterations)  # type: ignore[attr-defined]
        return res.eta

    def reference(k: int) -> np.ndarray:
        return ref.step(rec.X[k], rec.R[k]).eta

    for f in (step_u, step, reference):
        f.iters, f.internal, f.failed = [], [], False  # type: ignore[attr-defined]
    return ({"lagmpc step_u": step_u, "lagmpc step": step, "lagmpc reference": reference},
            [lean, checked, ref])


def bench_case(cfg: dict[str, Any], *, steps: int | None, classical: bool, seed: int = 0
               ) -> dict[str, Any]:
    """Benchmark one configuration; returns ``{SOLVER: stats, "_info": {...}}``."""
    rec = _record(cfg)
    K = rec.X.shape[0] if steps is None else min(steps, rec.X.shape[0])
    qp = build(cfg)[0].qp
    solvers, stateful = _ours(cfg, rec)
    solvers.update(peer_solvers(qp, rec))
    if classical:  # the classical DMPC with free moves over the whole horizon
        cls_cfg = copy.deepcopy(cfg)
        cls_cfg["controller"].update(a=0.0, N=int(cfg["controller"]["Np"]))
        cls_qp = build(cls_cfg)[0].qp
        solver = classical_daqp(cls_qp, rec)
        if solver is not None:
            solvers[f"classical DMPC, {cls_qp.n_eta} moves, daqp-whitened"] = solver
    for s in solvers.values():  # warm-up (compilation, first-call set-up), then forget it
        s(0)
        s.iters.clear()  # type: ignore[attr-defined]
        s.internal.clear()  # type: ignore[attr-defined]
    for obj in stateful:
        obj.reset()
    names = list(solvers)
    exact = qp.active_set
    rng = np.random.default_rng(seed)
    lam = None
    active = 0
    real = ~qp.constraints.slack_rows
    stars = []
    for k in range(K):  # the exact solution of every recorded QP, before any timing
        x, xp = rec.X[k], rec.Xp[k]
        w = qp.whitened_linear_term(qp.feedback_state(x, xp, rec.R[k]), rec.R[k])
        if exact is not None:
            star = exact.solve(None, qp.rhs(rec.Up[k], x, xp), w=w, warm_start=lam)
            lam = star.multipliers
            stars.append(star.x[:qp.n_eta].copy())
            active += bool(np.any(star.multipliers[real] > 0))
        else:
            stars.append(qp.unconstrained(w)[:qp.n_eta])
    errs: dict[str, list[float]] = {nm: [] for nm in names}
    failures = dict.fromkeys(names, 0)

    def call(name: str, k: int, times: dict[str, list[float]], check: bool) -> None:
        s = solvers[name]
        t0 = time.perf_counter()
        eta = s(k)
        times[name].append(time.perf_counter() - t0)
        if not check:
            return
        if getattr(s, "failed", False):
            failures[name] += 1
        elif not np.isnan(eta).any():
            errs[name].append(float(np.max(np.abs(eta - stars[k]))))

    # 1. interleaved per step in random order: every call meets caches the others evicted
    per_step: dict[str, list[float]] = {nm: [] for nm in names}
    for k in range(K):
        for j in rng.permutation(len(names)):
            call(names[j], k, per_step, True)
    n_logged = {nm: (len(solvers[nm].iters), len(solvers[nm].internal)) for nm in names}
    # 2. warm blocks of BLOCK consecutive steps per solver, blocks in random order: what a
    #    control loop that runs alone in its period sees (still no repeated QP)
    for obj in stateful:
        obj.reset()
    warm: dict[str, list[float]] = {nm: [] for nm in names}
    for b0 in range(0, K, BLOCK):
        for j in rng.permutation(len(names)):
            for k in range(b0, min(K, b0 + BLOCK)):
                call(names[j], k, warm, False)
    out: dict[str, Any] = {}
    for name in names:
        ni, nt = n_logged[name]
        st = _stats(warm[name], errs[name], list(solvers[name].iters)[:ni],
                    list(solvers[name].internal)[nt:], failures[name])
        st["per_step_median_us"] = float(np.median(per_step[name]) * 1e6)
        out[name] = st
    out["_info"] = {"steps": K, "active_share": active / K, "n_params": qp.n_eta,
                    "n_rows": qp.n_rows}
    return out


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
        cfg = load_scenario(scenario, settings=(*plant, *sets, REFERENCE))
        steps = 100 if quick else 300
        res = bench_case(cfg, steps=steps, classical=name in ("paper", "tight"))
        out["case_info"][name] = res.pop("_info")
        out["cases"][name] = res
    out["scaling"] = scaling(quick=quick)
    return out


def scaling(*, quick: bool = False
            ) -> dict[str, Any]:
    """Offline design time against Np and N; step time against constraint instants;
    closed-loop throughput on the nonlinear plant."""
    from lagmpc import CompiledMPC

    cfg = load_scenario("paper-helix", settings=(REFERENCE,))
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
    for case, sol in data["cases"].items():
        info = data["case_info"][case]
        lines.append(f"**{case}** — {info['steps']} steps, {info['n_params']} parameters, "
                     f"{info['n_rows']} constraint rows, active on {info['active_share']:.0%}"
                     " of the steps")
        lines.append("")
        lines.append("| solver | median µs | p90 µs | p99 µs | vs step_u | median µs, "
                     "interleaved per step | solver's own time, median µs | mean iterations "
                     "| max abs(η − η*) | failed steps |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|")
        base = sol["lagmpc step_u"]["median_us"]
        for name, st in sol.items():
            err = "–" if st["max_abs_err"] is None else f"{st['max_abs_err']:.1e}"
            it = "–" if st["iterations"] is None else f"{st['iterations']:.1f}"
            own = "–" if st["internal_median_us"] is None else f"{st['internal_median_us']:.1f}"
            ps = st.get("per_step_median_us")
            ps_s = "–" if ps is None else f"{ps:.1f}"
            lines.append(f"| {name} | {st['median_us']:.1f} | {st['p90_us']:.1f} "
                         f"| {st['p99_us']:.1f} | {st['median_us'] / base:.2f}× | {ps_s} "
                         f"| {own} | {it} | {err} | {st['failures']} |")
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
    from lagmpc_quadrotor.plotting import _plt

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

"""The warm-started dual active-set solver against gi_solve and DAQP on recorded tight QPs.

Run from the repository root::

    PYTHONPATH=$PWD/src python benchmarks/solver_bench.py [--steps K] [--repeats R]

What it does. It flies the ``tight`` bench case (``fast-circle``, nonlinear plant, exact
solver, 300 steps), records the whitened QP of every step -- ``w`` and ``gamma`` exactly as
``benchmarks/bench.py``'s ``_qp_data`` forms them, ``g = gamma d`` as ``ExactSolver.solve``
does -- and replays the sequence ``R`` times. Each step runs every solver once on that
step's QP, in a random order (no solver is timed twice on the same QP; each keeps its own
warm start from its previous step):

* ``warm_active_set``: the shipped exact solve of the compiled step,
  :func:`lagmpc.control._kernel.warm_active_set`, on the same QP in the kernel's own
  variables (``z0 = R^-1 (-w)``, ``gt = g``, ``K = s0``; :func:`daset_solve_z` from its
  persistent working set and factor, the whitened Goldfarb-Idnani path only when it does
  not certify an optimum), its work buffers laid out as the step passes them;
* ``daset``: :func:`lagmpc.qp._daset.daset_solve` warm-started from its previous working set
  *and factor* (the workspace persists), slacks ``s0 = g + G w`` given (the compiled step
  has them already: they are its unconstrained feasibility test);
* ``daset+s0``: the same, also forming ``s0`` inside the timed call (the standalone cost
  from ``(w, g)``, as DAQP's ``update`` + ``solve`` is);
* ``daset-refactor``: daset with the factor rebuilt every step (``O(|A|^3)``) for the
  previous step's active rows: what factor reuse saves;
* ``gi``: :func:`lagmpc.qp._gi.gi_solve` restarted from ``xi = -w`` (previous active rows
  tried first), the exact solve before the warm-started method;
* ``daqp``: DAQP on the same whitened QP (identity Hessian, unit rows): ``update(f=w,
  bupper=g)`` + ``solve()`` wall time, and DAQP's own ``info["solve_time"]``.

Wall times are ``perf_counter`` around one call from Python, so they include the call
overhead; the overhead of an empty compiled function with the same arguments is printed
and subtracted in the ``net`` column. A second, overhead-free figure runs the whole
sequence inside one compiled loop (mean per step, best of three passes).

Finally it times ``CompiledMPC.step_u`` and the kernel step as shipped (exact solve
``warm_active_set``) on the recorded states against a recompiled copy of the kernel step
with no exact solve at all (its ``warm_active_set`` global bound to a no-op: the kernel's
cost outside the solver; the package is not changed) and DAQP update+solve, interleaved
per step in random order.
"""

# The step timings drive a CompiledMPC's own buffers through its kernel and a recompiled copy
# of it (the floor without an exact solve), hence the private attributes.
# ruff: noqa: SLF001

from __future__ import annotations

import argparse
import sys
import time
import types
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lagmpc.jit import HAVE_NUMBA, njit_fast
from lagmpc.qp._daset import (
    DASET_OPTIMAL,
    daset_reset,
    daset_set_working,
    daset_slacks,
    daset_solve,
    workspace_sizes,
    workspace_views,
)
from lagmpc.qp._gi import gi_solve, gi_workspace


@njit_fast
def _daset_buf(G, Hs, w, g, s0, fb, ib, n, m, tol, max_iter, xi, lam):
    ws = workspace_views(fb, ib, n, m)
    return daset_solve(G, Hs, w, g, s0, ws, tol, max_iter, xi, lam, False)


@njit_fast
def _daset_buf_s0(G, Hs, w, g, s0, fb, ib, n, m, tol, max_iter, xi, lam):
    daset_slacks(G, w, g, s0)
    ws = workspace_views(fb, ib, n, m)
    return daset_solve(G, Hs, w, g, s0, ws, tol, max_iter, xi, lam, False)


@njit_fast
def _daset_refactor(G, Hs, w, g, s0, fb, ib, n, m, tol, max_iter, xi, lam):
    """daset with the factor rebuilt each step for the previous active rows (no reuse)."""
    ws = workspace_views(fb, ib, n, m)
    k = 0
    for i in range(m):
        if lam[i] > 0.0:
            k += 1
    rows = np.empty(k, dtype=np.int64)
    lam0 = np.empty(k)
    k = 0
    for i in range(m):
        if lam[i] > 0.0:
            rows[k] = i
            lam0[k] = lam[i]
            k += 1
    daset_set_working(ws, Hs, rows, k, lam0)
    return daset_solve(G, Hs, w, g, s0, ws, tol, max_iter, xi, lam, False)


@njit_fast
def _empty13(G, Hs, w, g, s0, fb, ib, n, m, tol, max_iter, xi, lam):
    return 0, 0, 0


@njit_fast
def _empty13gi(G, Hs, g, w, s, warm, n_warm, tol, max_iter, xi, lam, gwf, gwi):
    return 0, 0, 0


@njit_fast
def _loop_daset(G, Hs, W, g, S0, tols, fb, ib, xi, lam, reps):
    m, n = G.shape
    ch = 0
    for _ in range(reps):
        for i in range(ib.shape[0]):
            ib[i] = 0
        ws = workspace_views(fb, ib, n, m)
        daset_reset(ws)
        for k in range(W.shape[0]):
            _, c, _ = daset_solve(G, Hs, W[k], g[k], S0[k], ws, tols[k], 10 * (n + m), xi,
                                  lam, False)
            ch += c
    return ch


@njit_fast
def _loop_gi(G, Hs, W, g, S0, tols, xi, lam, gwf, gwi, reps):
    m, n = G.shape
    warm = np.empty(m, dtype=np.int64)
    s = np.empty(m)
    its = 0
    for _ in range(reps):
        for i in range(m):
            lam[i] = 0.0
        for k in range(W.shape[0]):
            nw = 0
            for i in range(m):
                if lam[i] > 0.0:
                    warm[nw] = i
                    nw += 1
            for i in range(m):
                s[i] = S0[k, i]
            _, it, _ = gi_solve(G, Hs, g[k], W[k], s, warm, nw, tols[k], 10 * (n + m), xi, lam,
                                gwf, gwi)
            its += it
    return its


@njit_fast
def _noop_warm_active_set(Ms, Ps, Gm, Hs, Rf, gt, K, z0, lam, wv, xi, gwf, gwi, cold):
    """No exact solve at all (``z`` stays the unconstrained point): the floor."""
    return 0, 0


@njit_fast
def _empty14(Ms, Ps, Gm, Hs, Rf, gt, K, z0, lam, wv, xi, gwf, gwi, cold):
    return 0, 0


def _step_with(warm_active_set: Any) -> Any:
    """``_kernel.step`` recompiled with its ``warm_active_set`` global bound to
    ``warm_active_set`` (the package is not changed)."""
    import numba

    from lagmpc.control import _kernel as kn

    py = kn.step.py_func
    if "warm_active_set" not in py.__code__.co_names:
        raise RuntimeError("the compiled kernel changed: update _step_with")
    glb = dict(kn.__dict__)
    glb["warm_active_set"] = warm_active_set
    f = types.FunctionType(py.__code__, glb, "step", py.__defaults__, py.__closure__)
    return numba.njit(fastmath={"reassoc", "contract", "nsz", "arcp"})(f)


def _kernel_buffers(n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Work buffers of :func:`lagmpc.control._kernel.warm_active_set` as the compiled step
    passes them: Goldfarb-Idnani's buffers first, the warm-started solver's persistent
    workspace at the tail (zeroed = empty working set)."""
    from lagmpc.control._kernel import daset_sizes

    gf, gi = gi_workspace(n, m)
    df, di = daset_sizes(n, m)
    return (np.concatenate([gf, np.zeros(df)]),
            np.concatenate([gi, np.zeros(di, dtype=np.int64)]))


def record(steps: int) -> dict[str, Any]:
    """Record the tight case and its whitened QPs (see the module docstring)."""
    import bench

    from lagmpc.control.compiled import kernel_data
    from lagmpc_quadrotor.scenarios import build, load_scenario

    scenario, sets = bench.CASES["tight"]
    cfg = load_scenario(scenario, settings=("plant='nonlinear'", *sets, bench.REFERENCE))
    rec = bench._record(cfg)
    K = min(steps, rec.X.shape[0])
    qp = build(cfg)[0].qp
    data = qp.data
    W, Gm = [], []
    for k in range(K):
        x, r, up = rec.X[k], rec.R[k], rec.Up[k]
        xp = None if k == 0 else rec.Xp[k]
        W.append(qp.whitened_linear_term(qp.feedback_state(x, xp, r), r))
        gamma = qp.rhs(up, x, xp)
        Gm.append(np.where(np.isfinite(gamma), gamma * data.d, np.inf))
    return {"cfg": cfg, "rec": rec, "K": K, "G": np.ascontiguousarray(data.G),
            "Hs": np.ascontiguousarray(data.Hs), "W": np.array(W), "g": np.array(Gm),
            "kernel": kernel_data(qp)}


def solver_timings(d: dict[str, Any], repeats: int, seed: int = 0) -> dict[str, Any]:
    """Interleaved per-step timings of daset, gi and DAQP on the recorded QPs."""
    G, Hs, W, g = d["G"], d["Hs"], d["W"], d["g"]
    K = d["K"]
    m, n = G.shape
    S0 = np.empty((K, m))
    tols = np.empty(K)
    for k in range(K):
        daset_slacks(G, W[k], g[k], S0[k])
        fin = np.isfinite(g[k])
        tols[k] = 1e-12 * (1 + np.abs(W[k]).max() + np.abs(g[k][fin]).max())  # gi_tolerance
    mi = 10 * (n + m)
    # references: cold gi_solve per step
    xref = np.empty((K, n))
    lr = np.zeros(m)
    gwf, gwi = gi_workspace(n, m)
    for k in range(K):
        gi_solve(G, Hs, g[k], W[k], S0[k].copy(), np.zeros(0, np.int64), 0, tols[k], mi,
                 xref[k], lr, gwf, gwi)
    nf, ni = workspace_sizes(n, m)
    st = {"daset": (np.zeros(nf), np.zeros(ni, np.int64)),
          "daset+s0": (np.zeros(nf), np.zeros(ni, np.int64)),
          "daset-refactor": (np.zeros(nf), np.zeros(ni, np.int64))}
    lam_rf = np.zeros(m)
    lam_gi = np.zeros(m)
    xi, lam = np.zeros(n), np.zeros(m)
    s_buf = np.empty(m)
    # the shipped exact solve of the compiled step on the same QPs in its own variables:
    # z0 = R^-1 (-w), gt = g, K = s0 (= g - Ms z0)
    from scipy.linalg import solve_triangular

    from lagmpc.control._kernel import warm_active_set

    kd = d["kernel"]
    Ms, Ps, Rf = (np.ascontiguousarray(kd.Ms), np.ascontiguousarray(kd.Ps),
                  np.ascontiguousarray(kd.Rf))
    Z0 = np.array([solve_triangular(Rf, -W[k]) for k in range(K)])
    kwf, kwi = _kernel_buffers(n, m)
    lam_k, wv_k, xi_k = np.zeros(m), np.zeros(n), np.zeros(n)
    names = ["warm_active_set", "daset", "daset+s0", "daset-refactor", "gi"]
    try:
        import daqp

        model = daqp.Model()
        model.setup(np.eye(n), W[0].copy(), np.array(G, order="C"),
                    np.where(np.isfinite(g[0]), g[0], 1e30), np.full(m, -1e30))
        names.append("daqp")
    except ImportError:
        daqp = None
    t = {k: [] for k in [*names, "daqp-internal"]}
    it = {k: [] for k in names}
    err = dict.fromkeys(names, 0.0)
    fails = dict.fromkeys(names, 0)
    pc = time.perf_counter
    # warm-up compilation
    _daset_buf(G, Hs, W[0], g[0], S0[0], *st["daset"], n, m, tols[0], mi, xi, lam)
    _daset_buf_s0(G, Hs, W[0], g[0], s_buf, *st["daset+s0"], n, m, tols[0], mi, xi, lam)
    _daset_refactor(G, Hs, W[0], g[0], S0[0], *st["daset-refactor"], n, m, tols[0], mi, xi,
                    lam_rf)
    _empty13(G, Hs, W[0], g[0], S0[0], *st["daset"], n, m, tols[0], mi, xi, lam)
    _empty13gi(G, Hs, g[0], W[0], s_buf, np.zeros(0, np.int64), 0, tols[0], mi, xi, lam, gwf,
               gwi)
    zk = Z0[0].copy()
    warm_active_set(Ms, Ps, G, Hs, Rf, g[0], S0[0], zk, lam_k, wv_k, xi_k, kwf, kwi, False)
    _empty14(Ms, Ps, G, Hs, Rf, g[0], S0[0], zk, lam_k, wv_k, xi_k, kwf, kwi, False)
    for b in st.values():
        b[0][:] = 0.0
        b[1][:] = 0
    over13, over11, over14 = [], [], []
    rng = np.random.default_rng(seed)
    for _ in range(repeats):
        for b in st.values():
            b[1][:] = 0  # cold at the start of each replay
        kwf[:] = 0.0
        kwi[:] = 0
        lam_gi[:] = 0.0
        lam_rf[:] = 0.0
        for k in range(K):
            w, gk, s0, tol = W[k], g[k], S0[k], tols[k]
            for name in rng.permutation(names):
                if name == "warm_active_set":
                    zk = Z0[k].copy()
                    t0 = pc()
                    code, ch = warm_active_set(Ms, Ps, G, Hs, Rf, gk, s0, zk, lam_k, wv_k, xi_k,
                                               kwf, kwi, False)
                    t[name].append(pc() - t0)
                    it[name].append(ch)
                    fails[name] += code != 0
                    err[name] = max(err[name], float(np.abs(Rf @ zk - xref[k]).max()))
                elif name == "daset-refactor":
                    fb, ib = st[name]
                    t0 = pc()
                    code, ch, _ = _daset_refactor(G, Hs, w, gk, s0, fb, ib, n, m, tol, mi, xi,
                                                  lam_rf)
                    t[name].append(pc() - t0)
                    it[name].append(ch)
                    fails[name] += code != DASET_OPTIMAL
                    err[name] = max(err[name], float(np.abs(xi - xref[k]).max()))
                elif name in ("daset", "daset+s0"):
                    fb, ib = st[name]
                    f = _daset_buf if name == "daset" else _daset_buf_s0
                    s_in = s0 if name == "daset" else s_buf
                    t0 = pc()
                    code, ch, _ = f(G, Hs, w, gk, s_in, fb, ib, n, m, tol, mi, xi, lam)
                    t[name].append(pc() - t0)
                    it[name].append(ch)
                    fails[name] += code != DASET_OPTIMAL
                    err[name] = max(err[name], float(np.abs(xi - xref[k]).max()))
                elif name == "gi":
                    warm = np.nonzero(lam_gi > 0)[0]
                    s_buf[:] = s0
                    t0 = pc()
                    code, its, _ = gi_solve(G, Hs, gk, w, s_buf, warm, warm.size, tol, mi, xi,
                                            lam_gi, gwf, gwi)
                    t["gi"].append(pc() - t0)
                    it["gi"].append(its)
                    fails["gi"] += code != 0
                    err["gi"] = max(err["gi"], float(np.abs(xi - xref[k]).max()))
                else:
                    bu = np.where(np.isfinite(gk), gk, 1e30)
                    t0 = pc()
                    model.update(f=w, bupper=bu)
                    x, _, flag, info = model.solve()
                    t["daqp"].append(pc() - t0)
                    t["daqp-internal"].append(info["solve_time"])
                    it["daqp"].append(info["iterations"])
                    fails["daqp"] += flag != 1
                    err["daqp"] = max(err["daqp"], float(np.abs(np.asarray(x) - xref[k]).max()))
            t0 = pc()
            _empty13(G, Hs, w, gk, s0, *st["daset"], n, m, tol, mi, xi, lam)
            over13.append(pc() - t0)
            t0 = pc()
            _empty13gi(G, Hs, gk, w, s_buf, np.zeros(0, np.int64), 0, tol, mi, xi, lam, gwf,
                       gwi)
            over11.append(pc() - t0)
            t0 = pc()
            _empty14(Ms, Ps, G, Hs, Rf, gk, s0, zk, lam_k, wv_k, xi_k, kwf, kwi, False)
            over14.append(pc() - t0)
    # overhead-free: whole sequence in one compiled loop
    loops = {}
    fb, ib = np.zeros(nf), np.zeros(ni, np.int64)
    _loop_daset(G, Hs, W, g, S0, tols, fb, ib, xi, lam, 1)
    _loop_gi(G, Hs, W, g, S0, tols, xi, lam, gwf, gwi, 1)
    best_d = best_g = np.inf
    for _ in range(3):  # best of three passes: the machine is shared
        t0 = pc()
        _loop_daset(G, Hs, W, g, S0, tols, fb, ib, xi, lam, repeats)
        best_d = min(best_d, pc() - t0)
        t0 = pc()
        _loop_gi(G, Hs, W, g, S0, tols, xi, lam, gwf, gwi, repeats)
        best_g = min(best_g, pc() - t0)
    loops["daset"] = best_d / (repeats * K)
    loops["gi"] = best_g / (repeats * K)
    return {"t": t, "it": it, "err": err, "fails": fails, "over13": float(np.median(over13)),
            "over11": float(np.median(over11)), "over14": float(np.median(over14)),
            "loops": loops, "n": n, "m": m,
            "scale": float(np.abs(xref).max())}


def step_timings(d: dict[str, Any], repeats: int, seed: int = 1) -> dict[str, Any]:
    """``CompiledMPC.step_u`` and its kernel step as shipped (exact solve
    :func:`lagmpc.control._kernel.warm_active_set`) against the same kernel with no exact
    solve (the floor outside the solver) and DAQP, interleaved per step in random order."""
    from lagmpc.control import _kernel as kn
    from lagmpc.control.compiled import CompiledMPC
    from lagmpc_quadrotor.scenarios import build

    rec, K = d["rec"], d["K"]
    a, c = (CompiledMPC(build(d["cfg"])[0]) for _ in range(2))
    k_floor = _step_with(_noop_warm_active_set)
    x0, r0 = np.ascontiguousarray(rec.X[0]), np.ascontiguousarray(rec.R[0])
    a.step_u(x0, r0)
    k_floor(x0, r0, c._fb, c._ib, c._st, c._wf, c._wi, c._out, c._info)
    names = ["step_u (shipped)", "kernel step (shipped: warm_active_set)",
             "kernel step (no exact solve: the floor outside the solver)"]
    try:  # DAQP update+solve on the same step's whitened QP, in the same interleaving
        import daqp

        G, W, g = d["G"], d["W"], d["g"]
        model = daqp.Model()
        model.setup(np.eye(G.shape[1]), W[0].copy(), np.array(G, order="C"),
                    np.where(np.isfinite(g[0]), g[0], 1e30), np.full(G.shape[0], -1e30))
        names.append("daqp update+solve (whitened QP, data given)")
    except ImportError:
        model = None
    t: dict[str, list[float]] = {nm: [] for nm in names}
    rng = np.random.default_rng(seed)
    pc = time.perf_counter
    for _ in range(repeats):
        for obj in (a, c):
            obj.reset()
        for k in range(K):
            x, r = np.ascontiguousarray(rec.X[k]), np.ascontiguousarray(rec.R[k])
            for name in rng.permutation(names):
                if name == names[0]:
                    st = a._st.copy()
                    wf, wi = a._wf.copy(), a._wi.copy()
                    t0 = pc()
                    a.step_u(x, r)
                    t[name].append(pc() - t0)
                    after = a._st.copy()
                    wf_after, wi_after = a._wf.copy(), a._wi.copy()
                    # the kernel-only timing replays the same state (and warm-start workspace)
                    a._st[:], a._wf[:], a._wi[:] = st, wf, wi
                    t0 = pc()
                    kn.step(x, r, a._fb, a._ib, a._st, a._wf, a._wi, a._out, a._info)
                    t[names[1]].append(pc() - t0)
                    a._st[:], a._wf[:], a._wi[:] = after, wf_after, wi_after
                elif name == "daqp update+solve (whitened QP, data given)":
                    bu = np.where(np.isfinite(g[k]), g[k], 1e30)
                    t0 = pc()
                    model.update(f=W[k], bupper=bu)
                    model.solve()
                    t[name].append(pc() - t0)
                elif name == names[2]:
                    st = c._st.copy()
                    t0 = pc()
                    k_floor(x, r, c._fb, c._ib, c._st, c._wf, c._wi, c._out, c._info)
                    t[name].append(pc() - t0)
                    c._st[:] = st
    return {"t": t}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--no-step", action="store_true", help="skip the CompiledMPC timing")
    p.add_argument("--seed", type=int, default=0, help="seed of the random call order")
    args = p.parse_args(argv)
    if not HAVE_NUMBA:
        print("numba is not available: timings would be of plain Python")
    d = record(args.steps)
    res = solver_timings(d, args.repeats, seed=args.seed)
    n, m, K = res["n"], res["m"], d["K"]
    print(f"tight (fast-circle): {K} steps x {args.repeats} replays, n = {n}, m = {m}; "
          f"interleaved per step in random order; medians")
    print(f"call overhead of an empty compiled function: {res['over14'] * 1e6:.2f} us "
          f"(14 args, warm_active_set), {res['over13'] * 1e6:.2f} us (13 args, daset), "
          f"{res['over11'] * 1e6:.2f} us (13 args, gi)")
    print("| solver | median us | net of call us | p90 us | p99 us | mean us | mean changes "
          "| fails | max abs(xi - xi_cold) |")
    print("|---|---|---|---|---|---|---|---|---|")
    over = {"warm_active_set": res["over14"], "daset": res["over13"],
            "daset+s0": res["over13"], "daset-refactor": res["over13"], "gi": res["over11"],
            "daqp": 0.0}
    for name in ("warm_active_set", "daset", "daset+s0", "daset-refactor", "gi", "daqp"):
        if name not in res["it"]:
            continue
        tt = np.asarray(res["t"][name]) * 1e6
        med = float(np.median(tt))
        net = med - over[name] * 1e6 if name != "daqp" else float("nan")
        print(f"| {name} | {med:.2f} | {net:.2f} | {np.percentile(tt, 90):.2f} "
              f"| {np.percentile(tt, 99):.2f} | {np.mean(tt):.2f} "
              f"| {np.mean(res['it'][name]):.2f} | {res['fails'][name]} "
              f"| {res['err'][name]:.1e} |")
    if "daqp" in res["it"]:
        ti = np.asarray(res["t"]["daqp-internal"]) * 1e6
        print(f"| daqp internal solve_time | {np.median(ti):.2f} | | "
              f"{np.percentile(ti, 90):.2f} | {np.percentile(ti, 99):.2f} | {np.mean(ti):.2f} "
              "| | | |")
    print(f"(|xi| up to {res['scale']:.1f}; 'changes' = working-set changes, DAQP: its "
          "iterations)")
    lp = res["loops"]
    print(f"whole sequence in one compiled loop (no call overhead; best of 3 passes), mean "
          f"per step: daset "
          f"{lp['daset'] * 1e6:.2f} us, gi {lp['gi'] * 1e6:.2f} us "
          f"({lp['gi'] / lp['daset']:.1f}x)")
    if "daqp" in res["it"]:
        dq = float(np.median(res["t"]["daqp"]))
        print(f"daset / daqp update+solve: {np.median(res['t']['daset']) / dq:.2f} "
              f"(daset+s0: {np.median(res['t']['daset+s0']) / dq:.2f})")
    if args.no_step:
        return
    s = step_timings(d, args.repeats, seed=args.seed + 1)
    print("\nCompiledMPC on the recorded tight states (interleaved, medians):")
    for name, tt in s["t"].items():
        print(f"  {name}: {np.median(tt) * 1e6:.2f} us (p90 {np.percentile(tt, 90) * 1e6:.2f})")
    names_s = list(s["t"])
    dq_name = "daqp update+solve (whitened QP, data given)"
    if dq_name in s["t"]:
        dq = float(np.median(s["t"][dq_name]))
        for name in names_s[:2]:
            print(f"  {name} / daqp update+solve (same run) = "
                  f"{np.median(s['t'][name]) / dq:.2f}")


if __name__ == "__main__":
    main()

"""Timing of the generated C step: natively (replay harness), through the ctypes binding, and
DAQP's own internal solve time on the same whitened QPs.

    PYTHONPATH=src python benchmarks/codegen_bench.py [--reps 200] [--json]
    PYTHONPATH=src python benchmarks/codegen_bench.py --flights   # single vs double flights
    PYTHONPATH=src python benchmarks/codegen_bench.py --profile   # where a native step goes

Cases: ``paper`` = paper-helix (the seed paper's design; constraints never bind) and
``tight`` = fast-circle (input-rate and soft tilt limits bind on most steps). For each case the
closed loop of the reference controller is recorded once; the native harness
(``bench_main.c``, generated with the library) replays the whole sequence ``--reps`` times
from ``init`` and times every ``step`` with ``clock_gettime``; the binding replays it through
:class:`lagmpc.codegen.CController`; DAQP is given each step's QP in our whitened variables
(identity Hessian, unit rows ``G``, ``w``, ``g = d * gamma``), in sequence order so that it
warm-starts from the previous working set as in a closed loop, and its ``info['solve_time']``
is reported beside its Python update+solve wall time. Medians and 99th percentiles over all
timed steps. The generated code is built twice: with the tested flags (``-O2``) and with
``-O3 -march=native``. The flags DAQP's own module was compiled with (its ``DW_AT_producer``
string; the PyPI wheel: GCC 14, ``-march=x86-64 -mtune=generic -O3 -fassociative-math
-fno-signed-zeros -fno-trapping-math``, i.e. the same baseline ISA as our ``-O2`` build) are
printed with the table.

``--profile`` instead builds the harness and the double-precision library with
``-D<PREFIX>_PROFILE`` at the tested flags: the step then reads the clock at the end of each of
its phases (``PH_*`` in the generated source) and the harness reports, per phase, the median
and the mean over all timed steps and how often it ran per step. The clock reads add to every
phase (about 20-30 ns each here), so the phases add up to more than an unprofiled step.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from lagmpc.codegen import CController, build_executable, generate, write_states
from lagmpc.codegen.build import STRICT_FLAGS
from lagmpc_quadrotor.scenarios import build, load_scenario, run
from lagmpc_quadrotor.scenarios.build import design_controller, design_model, needs_state_provider

REFERENCE = "controller.backend='reference'"
"""The cases are built as reference controllers (``build(cfg)[0]`` is a LaguerreMPC; the
compiled and C steps are made from it here): the scenario default is the compiled step."""

CASES = {"paper": ("paper-helix", []), "tight": ("fast-circle", [])}
COLD = 10  # first steps of each native replay reported apart (the cold start from init)


class _Recording:
    """The inner MPC of a scenario with a state provider, recording what its step sees."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.X, self.Up, self.R = inner, [], [], []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def step(self, x: Any, r: Any) -> Any:
        self.X.append(np.array(x, dtype=float))
        self.Up.append(np.array(self.inner.u_prev, dtype=float))
        self.R.append(np.array(r, dtype=float).reshape(-1))
        return self.inner.step(x, r)


def record_case(cfg: dict[str, Any]) -> dict[str, np.ndarray]:
    """The reference closed loop of ``cfg``: the states ``X`` its MPC's step saw (for a
    scenario with a state provider, the assembled state of the inner MPC), the previous
    states ``Xp``, the previous inputs ``Up`` and the references ``R``, one row per step."""
    if needs_state_provider(cfg):
        c = {**cfg["controller"], "backend": "reference"}
        rec = _Recording(design_controller({**cfg, "controller": c}, design_model(cfg)[0]))
        run(cfg, controller=rec)
        X = np.ascontiguousarray(rec.X)
        return {"X": X, "Xp": np.vstack([X[:1], X[:-1]]), "Up": np.array(rec.Up),
                "R": np.ascontiguousarray(rec.R)}
    res = run(cfg).result
    X = np.ascontiguousarray(res.states[:-1])
    Xp = np.vstack([X[:1], X[:-1]])
    Up = np.vstack([res.u_prev0[None, :], res.inputs[:-1]])
    return {"X": X, "Xp": Xp, "Up": Up, "R": np.ascontiguousarray(res.reference[:-1])}


def _stats(ns: np.ndarray) -> dict[str, float]:
    ns = np.asarray(ns, dtype=float)
    return {"median_us": float(np.median(ns)) / 1e3, "p99_us": float(np.percentile(ns, 99)) / 1e3,
            "max_us": float(ns.max()) / 1e3}


def _native(code: Any, states: Path, reps: int, flags: tuple[str, ...], name: str
            ) -> dict[str, float]:
    exe = build_executable(code, "bench", out=code.out_dir / name, flags=flags)
    rec = code.out_dir / f"{name}.out"
    times = code.out_dir / f"{name}.times"
    out = subprocess.run([str(exe), str(states), str(reps), str(rec), str(times)],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    m = int(code.dims["M"])
    raw = np.fromfile(rec, dtype=np.uint8).reshape(int(d["steps"]), -1)
    its = raw[:, 16 * m:].copy().view(np.int32)[:, 3]  # primary solver's iterations per step
    ns = np.fromfile(times, dtype="<i8").reshape(reps, int(d["steps"]))
    return {"median_us": d["median_ns"] / 1e3, "p99_us": d["p99_ns"] / 1e3,
            "max_us": d["max_ns"] / 1e3, "iterations_mean": float(its.mean()),
            "iterations_p99": float(np.percentile(its, 99)),
            # every replay starts from init (empty working set): its first steps are the
            # cold start; the p99 without the first COLD steps of each replay
            "p99_after_cold_us": float(np.percentile(ns[:, COLD:], 99)) / 1e3,
            "iterations_cold_mean": float(its[:COLD].mean())}


def _binding(mpc: Any, rec: dict[str, np.ndarray], reps: int, cache: Path
             ) -> tuple[dict[str, float], dict[str, float]]:
    c = CController(mpc, cache_dir=cache)
    X, R = rec["X"], rec["R"]
    out = {}
    for meth in ("step_u", "step"):
        f = getattr(c, meth)
        ns = []
        for rep in range(reps + 1):
            c.reset()
            for k in range(X.shape[0]):
                t0 = time.perf_counter_ns()
                f(X[k], R[k])
                t1 = time.perf_counter_ns()
                if rep:
                    ns.append(t1 - t0)
        out[meth] = _stats(np.array(ns))
    return out["step_u"], out["step"]


def _daqp(mpc: Any, rec: dict[str, np.ndarray], reps: int
          ) -> tuple[dict[str, float], dict[str, float], float] | None:
    try:
        import daqp
    except ImportError:
        return None
    qp = mpc.qp
    d = qp.data
    if d is None:
        return None
    K = rec["X"].shape[0]
    W, Gm = [], []
    for k in range(K):
        x, xp, r = rec["X"][k], rec["Xp"][k], rec["R"][k]
        W.append(qp.whitened_linear_term(qp.feedback_state(x, xp, r), r))
        Gm.append(qp.rhs(rec["Up"][k], x, xp) * d.d)
    internal, wall, iters = [], [], []
    for _ in range(reps):
        model = daqp.Model()
        model.setup(np.eye(d.n), W[0].copy(), np.array(d.G, order="C"), Gm[0].copy(),
                    np.full(d.n_rows, -1e30))
        for k in range(K):
            t0 = time.perf_counter_ns()
            model.update(f=W[k], bupper=Gm[k])
            _, _, flag, info = model.solve()
            wall.append(time.perf_counter_ns() - t0)
            internal.append(info["solve_time"] * 1e9)
            iters.append(info["iterations"])
            if flag != 1:
                raise RuntimeError(f"DAQP flag {flag} at step {k}")
    return _stats(np.array(internal)), _stats(np.array(wall)), float(np.mean(iters))


def daqp_build_flags() -> str | None:
    """The compiler and flags DAQP's extension module was built with, from the
    ``DW_AT_producer`` string its debug information carries (None if not found)."""
    import re

    try:
        import daqp
    except ImportError:
        return None
    path = getattr(daqp, "__file__", None)
    if not path:
        return None
    m = re.search(rb"GNU C[0-9]* [ -~]{0,400}", Path(path).read_bytes())
    return m.group().decode("ascii") if m else None


def run_codegen_bench(reps: int = 200, py_reps: int = 5, cache: Path | None = None
                      ) -> dict[str, Any]:
    """Measure every case; returns a JSON-friendly dict."""
    cache = Path(cache or tempfile.mkdtemp(prefix="lagmpc-cg-bench-"))
    out: dict[str, Any] = {"machine": f"{platform.processor() or platform.machine()}, "
                                      f"{platform.python_implementation()} "
                                      f"{platform.python_version()}", "cases": {},
                           "daqp_build": daqp_build_flags()}
    for case, (scenario, settings) in CASES.items():
        cfg = load_scenario(scenario, settings=[*settings, REFERENCE])
        rec = record_case(cfg)
        mpc = build(cfg)[0]
        row: dict[str, Any] = {"scenario": scenario, "steps": int(rec["X"].shape[0])}
        for prec in ("double", "single"):
            code = generate(mpc, cache / f"{case}-{prec}", precision=prec)
            row[f"bytes_{prec}"] = {"data": code.data_bytes, "workspace": code.workspace_bytes,
                                    "total": code.total_bytes}
        code = generate(mpc, cache / f"{case}-double", precision="double")
        states = code.out_dir / "states.bin"
        write_states(states, rec["X"], rec["R"])
        row["native_O2"] = _native(code, states, reps, STRICT_FLAGS, "bench_O2")
        row["native_O3_native"] = _native(code, states, reps,
                                          ("-std=c99", "-O3", "-march=native"), "bench_O3")
        code_s = generate(mpc, cache / f"{case}-single", precision="single")
        write_states(code_s.out_dir / "states.bin", rec["X"], rec["R"])
        row["native_single_O2"] = _native(code_s, code_s.out_dir / "states.bin", reps,
                                          STRICT_FLAGS, "bench_O2")
        code_g = generate(mpc, cache / f"{case}-single-gram", precision="single",
                          store_gram=True)
        write_states(code_g.out_dir / "states.bin", rec["X"], rec["R"])
        row["native_single_gram_O2"] = _native(code_g, code_g.out_dir / "states.bin", reps,
                                               STRICT_FLAGS, "bench_O2")
        row["binding_step_u"], row["binding_step"] = _binding(mpc, rec, py_reps, cache)
        dq = _daqp(mpc, rec, py_reps)
        if dq is not None:
            row["daqp_internal"], row["daqp_update_solve"], row["daqp_iterations"] = dq
        # share of constrained steps (the reference's own counts)
        ref = build(cfg)[0]
        act = 0
        for k in range(rec["X"].shape[0]):
            act += ref.step(rec["X"][k], rec["R"][k]).n_active > 0
        row["active_fraction"] = act / rec["X"].shape[0]
        out["cases"][case] = row
    return out


def markdown(data: dict[str, Any]) -> str:
    rows = [("native C step, double, -O2", "native_O2"),
            ("native C step, double, -O3 -march=native", "native_O3_native"),
            ("native C step, single (no Gram: GI), -O2", "native_single_O2"),
            ("native C step, single (Gram stored), -O2", "native_single_gram_O2"),
            ("C step via ctypes `step_u`", "binding_step_u"),
            ("C step via ctypes `step` (validated)", "binding_step"),
            ("DAQP internal `solve_time`, same whitened QP", "daqp_internal"),
            ("DAQP update+solve from Python", "daqp_update_solve")]
    cases = data["cases"]
    head = " | ".join(f"{c} median µs | {c} p99 µs" for c in cases)
    lines = [f"Machine: {data['machine']} (shared with other jobs while measured). "
             f"Our step: -O2 = {' '.join(STRICT_FLAGS)}; DAQP's module: "
             f"{data.get('daqp_build') or 'build flags unknown'}", "",
             "| | " + head + " |", "|---|" + "---:|" * (2 * len(cases))]
    for label, key in rows:
        cells = []
        for c in cases.values():
            s = c.get(key)
            cells += ([f"{s['median_us']:.2f}", f"{s['p99_us']:.2f}"] if s else ["-", "-"])
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines.append("")
    for name, c in cases.items():
        bd, bs = c["bytes_double"], c["bytes_single"]
        nat = c["native_O2"]
        lines.append(
            f"- {name} ({c['scenario']}, {c['steps']} steps, {100 * c['active_fraction']:.0f} % "
            f"with active rows; C step {nat['iterations_mean']:.1f} primary-solver iterations "
            f"per step (p99 {nat['iterations_p99']:.0f}), DAQP "
            f"{c.get('daqp_iterations', float('nan')):.1f} per solve; the first {COLD} steps "
            f"of a replay start cold from init, {nat['iterations_cold_mean']:.1f} iterations "
            f"each, and without them the -O2 p99 is {nat['p99_after_cold_us']:.2f} µs): "
            f"data + workspace "
            f"{bd['data']} + {bd['workspace']} = {bd['total']} B "
            f"double (Gram stored), {bs['data']} + {bs['workspace']} = {bs['total']} B "
            f"({bs['total'] / 1024:.1f} KiB) single (Gram not stored)")
    return "\n".join(lines)


def profile(reps: int = 100, cache: Path | None = None) -> str:
    """Per-phase breakdown of the native double-precision step (see the module notes)."""
    cache = Path(cache or tempfile.mkdtemp(prefix="lagmpc-cg-profile-"))
    rows: dict[str, dict[str, dict[str, float]]] = {}
    totals = {}
    for case, (scenario, settings) in CASES.items():
        cfg = load_scenario(scenario, settings=[*settings, REFERENCE])
        rec = record_case(cfg)
        code = generate(build(cfg)[0], cache / f"{case}-double", precision="double")
        states = code.out_dir / "states.bin"
        write_states(states, rec["X"], rec["R"])
        flags = (*STRICT_FLAGS, f"-D{code.prefix.upper()}_PROFILE")
        exe = build_executable(code, "bench", out=code.out_dir / "bench_profile", flags=flags)
        lines = subprocess.run([str(exe), str(states), str(reps)], capture_output=True,
                               text=True, check=True).stdout.splitlines()
        totals[case] = json.loads(lines[0])
        rows[case] = {ph["name"]: ph for ph in json.loads(lines[1])["phases"]}
    cases = list(rows)
    out = [f"Profiled native step, double, {' '.join(STRICT_FLAGS)} "
           f"-D<PREFIX>_PROFILE; {reps} replays; ns per step over all timed steps", "",
           "| phase | " + " | ".join(f"{c} median | {c} mean | {c} runs/step" for c in cases)
           + " |", "|---|" + "---:|" * (3 * len(cases))]
    for name in rows[cases[0]]:
        cells = []
        for c in cases:
            ph = rows[c][name]
            cells += [f"{ph['median_ns']:.0f}", f"{ph['mean_ns']:.0f}", f"{ph['per_step']:.2f}"]
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    cells = []
    for c in cases:
        cells += [f"{totals[c]['median_ns']:.0f}", f"{totals[c]['mean_ns']:.0f}", ""]
    out.append("| whole step (profiled) | " + " | ".join(cells) + " |")
    return "\n".join(out)


def flights(cache: Path | None = None, duration: float = 30.0) -> str:
    """Closed loops flown by the C step in double and single precision (nonlinear plant)."""
    from lagmpc.sim import compute_metrics, simulate
    from lagmpc_quadrotor.scenarios.build import TRACKED, scenario_input_bounds

    cache = Path(cache or tempfile.mkdtemp(prefix="lagmpc-cg-flights-"))
    lines = ["| scenario | precision | result | RMSE x, y, z (m) | max bound violation | "
             "largest du gap to double |", "|---|---|---|---|---:|---:|"]
    for scenario in ("paper-circle", "fast-circle"):
        cfg = load_scenario(scenario, settings=[f"duration={duration}", REFERENCE])
        inputs = {}
        for prec in ("double", "single"):
            mpc, plant, traj, _ = build(cfg)
            res = simulate(CController(mpc, precision=prec, cache_dir=cache), plant,
                           traj.outputs, duration=cfg["duration"], divergence_threshold=1e3)
            m = compute_metrics(res, scenario_input_bounds(cfg), channels=TRACKED,
                                transient=cfg["metrics"]["transient"])
            inputs[prec] = np.diff(res.inputs, axis=0)
            gap = (float(np.abs(inputs[prec] - inputs["double"]).max())
                   if inputs[prec].shape == inputs["double"].shape else float("nan"))
            lines.append(f"| {scenario} | {prec} | {res.message} | "
                         f"{', '.join(f'{v:.4f}' for v in m.rmse)} | {m.max_violation:.1e} | "
                         f"{gap:.1e} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=200, help="native replays of each sequence")
    p.add_argument("--py-reps", type=int, default=5, help="binding and DAQP replays")
    p.add_argument("--json", action="store_true")
    p.add_argument("--profile", action="store_true",
                   help="instead: per-phase breakdown of the native double-precision step")
    p.add_argument("--flights", action="store_true",
                   help="instead: fly paper-circle and fast-circle (30 s) with the C step in "
                        "double and single precision")
    args = p.parse_args(argv)
    if args.flights:
        print(flights())
        return 0
    if args.profile:
        print(profile(min(args.reps, 100)))
        return 0
    data = run_codegen_bench(args.reps, args.py_reps)
    print(json.dumps(data) if args.json else markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())

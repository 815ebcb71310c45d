"""The generated step and DAQP side by side on the same (emulated) chip, and on the host.

    PYTHONPATH=src python benchmarks/chip_bench.py [--reps 20] [--json]

On the chip: DAQP's C sources come from its PyPI sdist, downloaded into a temporary folder
when the benchmark runs (``pip download --no-binary daqp --no-deps daqp==<installed
version>``: the sdist itself, its build requirements as wheels; never committed), and are
cross-compiled for the Cortex-M4F in single precision (``-DDAQP_SINGLE_PRECISION``) with the
flags of our firmware (:func:`lagmpc.codegen.embedded.toolchain.firmware_flags`) into the
same bare-metal firmware, then run by the same emulator
(:class:`lagmpc.codegen.embedded.emulator.CortexM`, exact instruction counts). Each case's
reference closed loop is recorded once (``benchmarks/codegen_bench.py``: ``paper`` =
paper-helix, ``tight`` = fast-circle; and ``realistic`` = realistic-circle's first 10 s, the
inner MPC of the realistic robust design with the states its flight controller assembled);
DAQP solves each step's QP in our whitened variables
(identity Hessian, unit rows ``G``, linear term ``w``, bounds ``g = d * gamma``), updated in
sequence with ``daqp_update_ldp`` as the Python interface does, so it warm-starts from the
previous working set; our step (:class:`lagmpc.codegen.PILController`, single precision)
replays the same states and references. Reported: instructions per solve or step, median
and max, and the cycle estimate of our step.

On the host: one loop alternates, step by step, our double-precision C step's own time
(``clock_gettime`` around ``<prefix>_step`` in a native shim, called through ctypes) and
DAQP's ``info['solve_time']`` on that step's whitened QP, so both are timed under the same
conditions; medians and their ratio.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
import json
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lagmpc.codegen import BuildError, PILController, generate
from lagmpc.codegen.build import STRICT_FLAGS, find_compiler
from lagmpc.codegen.embedded.cycles import CycleModel
from lagmpc.codegen.embedded.emulator import CortexM
from lagmpc.codegen.embedded.toolchain import compile_firmware, firmware_flags
from lagmpc_quadrotor.scenarios import load_scenario
from lagmpc_quadrotor.scenarios.build import design_controller, design_model

_HARNESS = r"""
/* daqp_pil.c -- DAQP on the bare-metal firmware: the QP of one step in globals, updated
   and solved by the host (chip_bench.py). */
#include "api.h"
#include "utils.h"

c_float qp_H[QP_N * QP_N], qp_f[QP_N], qp_A[QP_M * QP_N], qp_bu[QP_M], qp_bl[QP_M];
int qp_sense[QP_M];
c_float qp_x[QP_N], qp_lam[QP_M];
static DAQPProblem qp;
static DAQPWorkspace work;
static DAQPResult res;

int daqp_pil_setup(void)
{
    c_float t = 0;
    qp.n = QP_N; qp.m = QP_M; qp.ms = 0;
    qp.H = qp_H; qp.f = qp_f; qp.A = qp_A; qp.bupper = qp_bu; qp.blower = qp_bl;
    qp.sense = qp_sense;
    res.x = qp_x; res.lam = qp_lam;
    return setup_daqp(&qp, &work, &t);
}

int daqp_pil_solve(void)
{
    daqp_update_ldp(DAQP_UPDATE_v | DAQP_UPDATE_d, &work, &qp);
    daqp_solve(&res, &work);
    return res.exitflag;
}

int main(void) { return daqp_pil_setup() + daqp_pil_solve(); }
"""

_SHIM = r"""
#define _POSIX_C_SOURCE 200809L
#include <time.h>
#include "lagmpc.h"
long long timed_step(lagmpc_workspace *ws, const lagmpc_real *x, const lagmpc_real *r,
                     lagmpc_real *u, int *code);
long long timed_step(lagmpc_workspace *ws, const lagmpc_real *x, const lagmpc_real *r,
                     lagmpc_real *u, int *code)
{
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    *code = lagmpc_step(ws, x, r, u, NULL);
    clock_gettime(CLOCK_MONOTONIC, &b);
    return (long long)(b.tv_sec - a.tv_sec) * 1000000000LL + (b.tv_nsec - a.tv_nsec);
}
"""


def _sibling(name: str) -> Any:
    key = f"lagmpc_benchmarks_{name}"
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, Path(__file__).with_name(f"{name}.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[key] = mod
    spec.loader.exec_module(mod)
    return mod


def fetch_daqp_sources(dest: Path) -> tuple[Path, str]:
    """DAQP's sdist (the installed version) downloaded and unpacked into ``dest``; returns
    its ``csrc`` folder and version."""
    from importlib.metadata import version

    import daqp  # noqa: F401 -- the host side needs it too

    ver = version("daqp")
    subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--no-binary", "daqp",
                    "--no-deps", f"daqp=={ver}", "-d", str(dest)], check=True)
    sdist = next(dest.glob("daqp-*.tar.gz"))
    with tarfile.open(sdist) as tf:
        tf.extractall(dest, filter="data")
    return next(dest.glob("daqp-*/csrc")), ver


def build_daqp(csrc: Path, n: int, m: int, out: Path) -> tuple[Path, str]:
    """DAQP (single precision) and the harness cross-compiled for the Cortex-M4F; returns
    the ELF and how the warnings were treated."""
    harness = out.parent / "daqp_pil.c"
    harness.write_text(_HARNESS)
    srcs = [harness, *sorted((csrc / "src").glob("*.c"))]
    defs = ["-DDAQP_SINGLE_PRECISION", f"-DQP_N={n}", f"-DQP_M={m}"]
    try:
        return compile_firmware(srcs, out, precision="single", include=[csrc / "include"],
                                extra_flags=defs)[0], "warnings as errors"
    except BuildError as exc:
        n_warn = str(exc).count("warning:") + str(exc).count("error:")
        elf = compile_firmware(srcs, out, precision="single", include=[csrc / "include"],
                               extra_flags=[*defs, "-Wno-error"])[0]
        return elf, f"-Wno-error ({n_warn} diagnostics with the strict flags)"


def _stats(a: Any) -> dict[str, float]:
    a = np.asarray(a, dtype=float)
    return {"median": float(np.median(a)), "max": float(a.max()), "mean": float(a.mean())}


def _whitened(mpc: Any, rec: dict[str, np.ndarray]) -> tuple[list, list]:
    qp = mpc.qp
    W, Gm = [], []
    for k in range(rec["X"].shape[0]):
        x, xp, r = rec["X"][k], rec["Xp"][k], rec["R"][k]
        W.append(qp.whitened_linear_term(qp.feedback_state(x, xp, r), r))
        Gm.append(qp.rhs(rec["Up"][k], x, xp) * qp.data.d)
    return W, Gm


def _on_chip(mpc: Any, rec: dict[str, np.ndarray], W: list, Gm: list, csrc: Path,
             work: Path, cache: Path) -> dict[str, Any]:
    import daqp

    d = mpc.qp.data
    X, R = rec["X"], rec["R"].reshape(rec["X"].shape[0], -1)
    out: dict[str, Any] = {}
    for label, gram in (("lagmpc single", False), ("lagmpc single, Gram stored", True)):
        flags: tuple[str, ...] = ()
        pil = PILController(mpc, store_gram=gram, cache_dir=cache)
        for k in range(X.shape[0]):
            pil.step_u(X[k], R[k])
        n = pil.instruction_counts
        cyc = [e.cycles for e in pil.cycle_estimates]
        out[label] = {"instructions": _stats(n), "cycles": _stats(cyc),
                      "flash": pil.firmware.sizes.flash, "extra_flags": list(flags),
                      "first10_instructions": int(n[:10].sum())}
    elf, warn = build_daqp(csrc, d.n, d.n_rows, work / f"daqp_{d.n}x{d.n_rows}.elf")
    m = CortexM(elf)
    model = CycleModel(m.read)
    f32 = np.float32
    m.write(m.address("qp_H"), np.eye(d.n, dtype=f32).tobytes())
    m.write(m.address("qp_A"), np.ascontiguousarray(d.G, dtype=f32).tobytes())
    m.write(m.address("qp_bl"), np.full(d.n_rows, -1e30, f32).tobytes())
    m.write(m.address("qp_f"), np.asarray(W[0], f32).tobytes())
    m.write(m.address("qp_bu"), np.asarray(Gm[0], f32).tobytes())
    setup = m.call("daqp_pil_setup")
    host = daqp.Model()
    host.setup(np.eye(d.n), W[0].copy(), np.array(d.G, order="C"), Gm[0].copy(),
               np.full(d.n_rows, -1e30))
    counts, cycles, gaps, flags_bad = [], [], [], 0
    for k in range(len(W)):
        m.write(m.address("qp_f"), np.asarray(W[k], f32).tobytes())
        m.write(m.address("qp_bu"), np.asarray(Gm[k], f32).tobytes())
        run = m.call("daqp_pil_solve")
        counts.append(run.instructions)
        est = model.estimate(run)
        cycles.append(np.nan if est is None else est.cycles)
        flags_bad += int(run.value != 1)
        host.update(f=W[k], bupper=Gm[k])
        xh = np.asarray(host.solve()[0])
        xc = np.frombuffer(m.read(m.address("qp_x"), 4 * d.n), f32)
        gaps.append(float(np.abs(xc - xh).max() / max(1.0, np.abs(xh).max())))
    out["daqp single"] = {"instructions": _stats(counts), "cycles": _stats(cycles),
                          "setup_instructions":
                          setup.instructions, "not_optimal": flags_bad, "warnings": warn,
                          "flash": m.elf.sizes.flash, "x_gap_max": float(max(gaps)),
                          "first10_instructions": int(sum(counts[:10]))}
    return out


def _host_interleaved(mpc: Any, rec: dict[str, np.ndarray], W: list, Gm: list, reps: int,
                      work: Path) -> dict[str, Any]:
    import daqp

    code = generate(mpc, work / "host", precision="double")
    shim = code.out_dir / "timed_step.c"
    shim.write_text(_SHIM)
    lib = code.out_dir / "libtimed.so"
    cc = find_compiler()
    if cc is None:
        raise BuildError("no C compiler")
    subprocess.run([cc, *STRICT_FLAGS, "-fPIC", "-shared", "-o", str(lib), str(shim),
                    *(str(s) for s in code.sources), "-lm"], check=True)
    so = ctypes.CDLL(str(lib))
    so.lagmpc_workspace_size.restype = ctypes.c_size_t
    so.timed_step.restype = ctypes.c_longlong
    so.timed_step.argtypes = [ctypes.c_void_p] * 4 + [ctypes.POINTER(ctypes.c_int)]
    ws = ctypes.create_string_buffer(so.lagmpc_workspace_size())
    X = np.ascontiguousarray(rec["X"])
    R = np.ascontiguousarray(rec["R"].reshape(X.shape[0], -1))
    u = np.zeros(mpc.qp.n_u)
    rc = ctypes.c_int(0)
    d = mpc.qp.data
    ours, theirs = [], []
    for _ in range(reps):
        so.lagmpc_init(ws)
        model = daqp.Model()
        model.setup(np.eye(d.n), W[0].copy(), np.array(d.G, order="C"), Gm[0].copy(),
                    np.full(d.n_rows, -1e30))
        for k in range(X.shape[0]):
            ours.append(so.timed_step(ws, X[k].ctypes.data, R[k].ctypes.data, u.ctypes.data,
                                      ctypes.byref(rc)))
            model.update(f=W[k], bupper=Gm[k])
            theirs.append(model.solve()[3]["solve_time"] * 1e9)
    ours_a, theirs_a = np.array(ours, float), np.array(theirs, float)
    return {"lagmpc_step_us": _stats(ours_a / 1e3), "daqp_solve_time_us":
            _stats(theirs_a / 1e3), "ratio_of_medians": float(np.median(ours_a)
                                                              / np.median(theirs_a)),
            "median_of_ratios": float(np.median(ours_a / theirs_a)), "reps": reps}


CASES = {"realistic": ("realistic-circle", ["duration=10.0"])}
"""Beyond codegen_bench's cases: the realistic robust design's inner MPC (34 variables,
750 rows), its states assembled by the flight controller's Kalman filter and lag source."""


def run_chip_bench(reps: int = 20, cases: tuple[str, ...] = ("paper", "tight", "realistic")
                   ) -> dict[str, Any]:
    """Every case on the chip and on the host; a JSON-friendly dict."""
    cb = _sibling("codegen_bench")
    with tempfile.TemporaryDirectory(prefix="lagmpc-chip-") as tmp:
        work = Path(tmp)
        csrc, ver = fetch_daqp_sources(work / "sdist")
        out: dict[str, Any] = {"daqp_version": ver, "flags": list(firmware_flags(
            "cortex-m4f", "single")), "cases": {}}
        for case in cases:
            scenario, settings = {**cb.CASES, **CASES}[case]
            cfg = load_scenario(scenario, settings=[*settings, cb.REFERENCE])
            rec = cb.record_case(cfg)
            c = {**cfg["controller"], "backend": "reference"}  # (the inner MPC of a provider)
            mpc = design_controller({**cfg, "controller": c}, design_model(cfg)[0])
            W, Gm = _whitened(mpc, rec)
            (work / case).mkdir()
            out["cases"][case] = {
                "scenario": scenario, "steps": len(W), "n_z": mpc.qp.data.n,
                "n_rows": mpc.qp.data.n_rows,
                "chip": _on_chip(mpc, rec, W, Gm, csrc, work / case, work / "cache"),
                "host": _host_interleaved(mpc, rec, W, Gm, reps, work / case)}
    return out


def markdown(data: dict[str, Any]) -> str:
    """The tables (chip, host) and their conditions."""
    lines = ["On an emulated Cortex-M4F (unicorn; exact instruction counts; cycles are an "
             "estimate at 168 MHz, see lagmpc.codegen.embedded.cycles). Same flags for both: "
             f"`{' '.join(f for f in data['flags'] if not f.startswith(('-ff', '-fd', '-g')))}`"
             f" (DAQP's sources with `-Wno-error`); DAQP {data['daqp_version']} from its sdist, "
             "single precision, warm-started in sequence.", "",
             "| case | solver | instructions median | max | first 10 steps | est. cycles "
             "median | flash [B] |", "|---|---|---:|---:|---:|---:|---:|"]
    for name, c in data["cases"].items():
        for label, s in c["chip"].items():
            cyc = s.get("cycles")
            cyc_txt = "-" if cyc is None else f"{cyc['median']:,.0f}"
            note = ""
            if s.get("extra_flags"):
                note = f" (`{' '.join(s['extra_flags'])}`)"
            if "warnings" in s:
                note = f" ({s['warnings']}; x within {s['x_gap_max']:.1e} of host DAQP)"
            lines.append(f"| {name} ({c['scenario']}, {c['n_z']} vars, {c['n_rows']} rows, "
                         f"{c['steps']} steps) | {label}{note} | "
                         f"{s['instructions']['median']:,.0f} | {s['instructions']['max']:,.0f}"
                         f" | {s['first10_instructions']:,} | {cyc_txt} | {s['flash']:,} |")
    lines += ["", "On the host, one interleaved loop (our double-precision C step timed "
              "inside C with clock_gettime; DAQP's own solve_time):", "",
              "| case | lagmpc step median [µs] | DAQP solve_time median [µs] | ratio of "
              "medians | median of per-step ratios |", "|---|---:|---:|---:|---:|"]
    for name, c in data["cases"].items():
        h = c["host"]
        lines.append(f"| {name} | {h['lagmpc_step_us']['median']:.2f} | "
                     f"{h['daqp_solve_time_us']['median']:.2f} | {h['ratio_of_medians']:.2f} "
                     f"| {h['median_of_ratios']:.2f} |")
    return "\n".join(lines) + "\n"


def headline(data: dict[str, Any]) -> str:
    """One sentence for the README: per case, our step (the variant that fits a small chip:
    Gram not stored) over DAQP's solve, in instructions on the emulated Cortex-M4F, at the
    median and at the max."""
    parts = []
    for name, c in data["cases"].items():
        a = c["chip"]["lagmpc single"]["instructions"]
        b = c["chip"]["daqp single"]["instructions"]
        parts.append(f"{name} ({c['n_z']} × {c['n_rows']}) {a['median'] / b['median']:.2f}× at "
                     f"the median, {a['max'] / b['max']:.2f}× at the max")
    return (f"Our single-precision step (Gram not stored) over DAQP {data['daqp_version']}'s "
            "solve, in instructions on the same emulated chip and the same recorded QPs, both "
            f"built with our flags: {'; '.join(parts)}.\n")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=20, help="host replays of each sequence")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    data = run_chip_bench(args.reps)
    print(json.dumps(data) if args.json else markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())

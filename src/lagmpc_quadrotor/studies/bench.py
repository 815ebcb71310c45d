"""The benchmarks as studies: ``lagmpc bench`` (the online step against the peer QP solvers)
and ``lagmpc codegen-bench`` (the generated C step against DAQP).

Both live in ``benchmarks/`` of a source checkout, outside the installed package: they import
the peer solvers (the ``bench`` extra), which are no dependency of the library. These studies
load them from there.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from ..scenarios import ConfigError
from .base import Progress, Results, Study

__all__ = ["BENCH", "CHIP_BENCH", "CODEGEN_BENCH", "load_benchmark"]

_ROOT = Path(__file__).resolve().parents[3]


def load_benchmark(name: str = "bench", *, root: Path | None = None) -> ModuleType | None:
    """``benchmarks/<name>.py`` of the source checkout (``root``, default this file's), or
    ``None`` outside one."""
    key = f"lagmpc_benchmarks_{name}"
    if key in sys.modules:
        return sys.modules[key]
    path = (_ROOT if root is None else root) / "benchmarks" / f"{name}.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(key, path)
    if spec is None or spec.loader is None:
        return None
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module
    spec.loader.exec_module(module)
    return module


def _need(name: str) -> ModuleType:
    mod = load_benchmark(name)  # (looked up at call time: the tests replace it)
    if mod is None:
        raise ConfigError(f"the benchmark runs from a source checkout (benchmarks/{name}.py), "
                          "with pip install -e '.[bench]'")
    return mod


def _dumps(obj: Any) -> str:
    from lagmpc.sim.metrics import finite_or_none

    return json.dumps(finite_or_none(obj), allow_nan=False)


def bench_headline(data: dict[str, Any]) -> str:
    """The README's table: per case, our compiled step against DAQP on the same whitened QP
    (median µs, and DAQP's own solve time)."""
    lines = ["| case | constraint rows | active on | lagmpc `step_u` [µs] | DAQP, same whitened "
             "QP, update+solve [µs] | DAQP's own solve [µs] | ratio |",
             "|---|---|---|---|---|---|---|"]
    for name, s in data["cases"].items():
        info = data["case_info"][name]
        ours, daqp = s.get("lagmpc step_u"), s.get("daqp-whitened")
        if ours is None or daqp is None:
            continue
        own = daqp.get("internal_median_us")
        lines.append(f"| {name} | {info['n_rows']} | {info['active_share']:.0%} "
                     f"| {ours['median_us']:.1f} | {daqp['median_us']:.1f} "
                     f"| {'–' if own is None else f'{own:.1f}'} "
                     f"| {ours['median_us'] / daqp['median_us']:.2f}× |")
    return "\n".join(lines) + "\n"


def _run_bench(args: argparse.Namespace, progress: Progress) -> Results:
    bench = _need("bench")
    task = getattr(progress, "task", progress.message)
    data = bench.run_bench(quick=args.quick, progress=task)
    md = bench.bench_markdown(data)
    text = _dumps(data) if args.json else md
    if args.out is None:  # printed only
        return Results(text=text)
    return Results(text=text, files={"bench.json": json.dumps(data, indent=2) + "\n",
                                     "bench.md": md, "headline.md": bench_headline(data)},
                   figures={"scaling.png": lambda: bench.plot_scaling(data)})


def _bench_arguments(b: argparse.ArgumentParser) -> None:
    b.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    b.add_argument("--quick", action="store_true", help="fewer steps, no Np = 500 case")
    b.add_argument("--out", default=None, metavar="DIR",
                   help="also write bench.md, bench.json and scaling.png to DIR")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress messages or bar")


BENCH = Study(
    name="bench", help="benchmark the online step against peer QP solvers",
    description="Time our compiled and reference steps, daqp, quadprog, osqp and the classical "
                "DMPC on recorded closed-loop QPs.",
    add_arguments=_bench_arguments, run=_run_bench, common_options=False,
    writes=lambda args: args.out is not None, readme_blocks={"bench": "headline.md"})
"""The study: ``lagmpc bench``."""


def _run_codegen_bench(args: argparse.Namespace, progress: Progress) -> Results:
    cb = _need("codegen_bench")
    progress.message("codegen-bench: native C step, ctypes binding and DAQP on recorded QPs")
    data = cb.run_codegen_bench(reps=args.reps, py_reps=args.py_reps)
    md = cb.markdown(data)
    return Results(text=md, files={"codegen.md": md,
                                   "codegen.json": json.dumps(data, indent=1) + "\n"})


def _codegen_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reps", type=int, default=200, help="native replays of each sequence")
    p.add_argument("--py-reps", type=int, default=5, help="binding and DAQP replays")


CODEGEN_BENCH = Study(
    name="codegen-bench", help="time the generated C step against DAQP on recorded QPs",
    description="Build the generated C step of the paper and tight designs, replay recorded "
                "closed-loop states natively and through the ctypes binding, and time DAQP on "
                "the same whitened QPs; writes codegen.md/json.",
    add_arguments=_codegen_arguments, run=_run_codegen_bench, figures=False, slow=True)
"""The study: ``lagmpc codegen-bench``."""


def _run_chip_bench(args: argparse.Namespace, progress: Progress) -> Results:
    cb = _need("chip_bench")
    progress.message("chip-bench: our step and DAQP (from its sdist) on the emulated "
                     "Cortex-M4F, then interleaved on the host")
    data = cb.run_chip_bench(reps=args.reps)
    md = cb.markdown(data)
    return Results(text=md, files={"chip.md": md, "headline.md": cb.headline(data),
                                   "chip.json": json.dumps(data, indent=1) + "\n"})


def _chip_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reps", type=int, default=20, help="host replays of each sequence")


CHIP_BENCH = Study(
    name="chip-bench", help="the generated step and DAQP on the same emulated Cortex-M4F",
    description="Cross-compile DAQP (its PyPI sdist, downloaded to a temporary folder) and "
                "the generated step with the same flags, run both on the emulated Cortex-M4F "
                "on the recorded whitened QPs of the paper, tight and realistic cases (exact "
                "instructions per solve), then time both in one interleaved host loop; "
                "writes chip.md/json and headline.md. Needs the cross toolchain, the embedded "
                "and bench extras, and the package index.",
    add_arguments=_chip_arguments, run=_run_chip_bench, figures=False,
    readme_blocks={"chip": "headline.md"}, slow=True)
"""The study: ``lagmpc chip-bench`` (the sibling of ``codegen-bench``)."""

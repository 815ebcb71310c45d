"""Processor-in-the-loop: a scenario flown by its generated step on an emulated Cortex-M4F.

The scenario's Laguerre design is generated in C (:func:`lagmpc.codegen.generate`; for a
scenario with a state provider, the whole flight controller,
:func:`lagmpc.codegen.generate_flight`: Kalman filter, state assembly, step and mixer),
cross-compiled with the bare-metal firmware (``arm-none-eabi-gcc``, ``-O2 -std=c99``, warnings
as errors) and run by :class:`lagmpc.codegen.PILController` (or
:class:`~lagmpc.codegen.PILFlightController`; unicorn's Cortex-M4 model, in
process) in the scenario's closed loop (our nonlinear plant, or RotorPy); the same design's
host C step (:class:`lagmpc.codegen.CController`, same precision) flies the same scenario, and
the two outcomes are compared bit for bit. Reported: exact instructions per step (median,
p99, max), the cycle estimate at 168 MHz (:mod:`lagmpc.codegen.embedded.cycles`), flash and
RAM from the ELF with the stack's measured high-water mark.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from ..scenarios import ConfigError, load_scenario, run
from ..scenarios.build import (
    design_controller,
    design_model,
    flight_controller,
    needs_state_provider,
)
from .base import Progress, Published, Results, Study

__all__ = ["CHIP", "STUDY", "headline_markdown", "pil_markdown", "pil_study"]

CHIP = {"name": "STM32F405", "clock_mhz": 168, "flash": 1 << 20, "sram": 128 << 10,
        "ccm": 64 << 10}
"""The reference chip: a Crazyflie's STM32F405 (Cortex-M4F, 1 MiB flash, 128 KiB SRAM plus
64 KiB core-coupled RAM)."""

COUNTING = (
    "Instructions are exact counts: unicorn's Cortex-M4 model executes the firmware and a "
    "native block hook adds the decoded Thumb-2 length of every executed block (IT-skipped "
    "instructions included, as the core and QEMU count them); QEMU's TCG-plugin count of the "
    "same firmware agrees up to the markers' constant (tests/embedded). Unicorn runs in "
    "process, so the exchange with the host plant is plain memory writes and reads, "
    "deterministic, at about 100 M instructions/s. Cycles are an ESTIMATE: exact "
    "instruction-class counts (capstone) priced with ARM's Cortex-M4 TRM timings (VADD/VMUL 1, "
    "VDIV/VSQRT 14, loads 2 or 1 pipelined, LDM/STM 1+N, taken branch +2), code fetch assumed "
    "to hit the STM32F405's ART accelerator in front of its 5 flash wait states at 168 MHz.")
"""How the figures were obtained (printed with every table)."""


def _stats(a: np.ndarray) -> dict[str, float]:
    a = np.asarray(a, dtype=float)
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)),
            "max": float(a.max()), "mean": float(a.mean())}


def pil_study(cfg: dict[str, Any], *, precision: str = "single", store_gram: bool | None = None,
              flash_reads: bool = False, host_check: bool = True, python_check: bool = False,
              extra_flags: tuple[str, ...] = (), progress: Any = None) -> dict[str, Any]:
    """Fly ``cfg`` with its generated step on the emulated Cortex-M4F (and on the host).

    Parameters
    ----------
    cfg : dict
        A validated scenario configuration whose ``controller.kind`` is ``"laguerre"``.
    precision : {"single", "double"}
    store_gram : bool, optional
        See :func:`lagmpc.codegen.generate`.
    flash_reads : bool
        Also count data words read from flash (the pessimistic cycle figure; slower).
    host_check : bool
        Also fly the same C on the host (same precision) and compare.
    python_check : bool
        Also fly the Python closed loop (the reference backend, double precision) and report
        its outcome and error.
    extra_flags : tuple of str
        Appended to the target's compiler flags (reported with the figures).
    progress : callable, optional
        ``progress(k, total)`` per step.

    Returns
    -------
    dict
        JSON-friendly: ``instructions``, ``cycles`` (and ``cycles_flash``) statistics, the
        per-step ``counts``, ``sizes``, ``outcome``, ``rmse`` (steady, 3-D, m),
        ``suboptimal_steps`` (QP not converged), ``fallbacks``, ``min_input_margin`` (the
        applied inputs' least distance to their hard bounds and rate bounds; negative is a
        violation), ``inputs_within_bounds`` (that margin is at least minus the target's
        rounding of the bounds, 2 ulp of the largest), ``equal_to_host`` and
        ``max_state_gap`` (relative, see :func:`_relative_gap`), and ``python`` (the Python
        loop's outcome).
    """
    from lagmpc.codegen import CController, CFlightController, PILController, PILFlightController

    if cfg["controller"]["kind"] != "laguerre":
        raise ConfigError("the PIL study needs controller.kind = 'laguerre' (an online QP)")
    whole = needs_state_provider(cfg)
    pil: Any
    if whole:  # the filter, the state assembly, the step and the mixer, all on the chip
        pil = PILFlightController(flight_controller(cfg, mixer=True), precision=precision,
                                  store_gram=store_gram, flash_reads=flash_reads,
                                  extra_flags=extra_flags)
    else:
        c = {**cfg["controller"], "backend": "reference"}
        mpc = design_controller({**cfg, "controller": c}, design_model(cfg)[0])
        pil = PILController(mpc, precision=precision, store_gram=store_gram,
                            flash_reads=flash_reads, extra_flags=extra_flags)
    flown = run(cfg, controller=pil, progress=progress)
    res = flown.result
    counts = pil.instruction_counts
    est = pil.cycle_estimates
    fw = pil.firmware
    stack = pil.stack_bytes
    out: dict[str, Any] = {
        "scenario": cfg["name"], "plant": cfg["plant"], "steps": int(counts.size),
        "component": "flight controller" if whole else "step",
        "precision": precision, "store_gram": pil.warm_dual_active_set,
        "compiler": fw.compiler, "flags": list(fw.flags), "extra_flags": list(extra_flags),
        "outcome": res.message,
        "success": bool(res.success), "fallbacks": int(flown.metrics.fallbacks),
        "instructions": _stats(counts), "counts": counts.tolist(),
        "cycles": _stats(np.array([e.cycles for e in est])),
        "sizes": {"text": fw.sizes.text, "data": fw.sizes.data, "bss": fw.sizes.bss,
                  "flash": fw.sizes.flash, "stack": stack, "ram": fw.ram_bytes(stack)},
        "clock_hz": est[0].clock_hz if est else None,
    }
    if flash_reads and est:
        out["cycles_flash"] = _stats(np.array([e.cycles_flash for e in est]))
    if host_check:
        ref = (CFlightController(flight_controller(cfg, mixer=True), precision=precision,
                                 store_gram=store_gram) if whole else
               CController(mpc, precision=precision, store_gram=store_gram))
        host = run(cfg, controller=ref).result
        same = host.inputs.shape == res.inputs.shape
        out["equal_to_host"] = bool(same and np.array_equal(host.inputs, res.inputs)
                                    and np.array_equal(host.states, res.states))
        out["max_input_gap"] = (float(np.abs(host.inputs - res.inputs).max()) if same
                                else None)
        out["host_outcome"] = host.message
        out["max_state_gap"] = _relative_gap(res.states, host.states) if same else None
    if python_check:  # the reference: the Python closed loop, double precision
        py = run(cfg)
        out["python"] = {"outcome": py.result.message, "success": bool(py.result.success),
                         "rmse": _rmse_3d(py), "fallbacks": int(py.metrics.fallbacks)}
    out["rmse"] = _rmse_3d(flown)
    m = flown.metrics
    out["suboptimal_steps"] = int(m.qp_nonconverged)
    margin = float(min(min(m.u_margin_low), min(m.u_margin_high),
                       min(m.du_margin_low), min(m.du_margin_high)))
    b = flown.bounds
    finite = np.concatenate([np.atleast_1d(np.asarray(v, dtype=float))
                             for v in (b.u_min, b.u_max, b.du_min, b.du_max) if v is not None])
    finite = finite[np.isfinite(finite)]
    scale = float(np.abs(finite).max()) if finite.size else 1.0
    # the target clamps to its own representation of the bounds (float rounds them)
    ulp = float(np.finfo(np.float32 if precision == "single" else np.float64).eps)
    out["min_input_margin"] = margin
    out["inputs_within_bounds"] = margin >= -2.0 * ulp * max(1.0, scale)
    return out


def _rmse_3d(flown: Any) -> float:
    """The steady 3-D position RMS error (after ``metrics.transient``; the whole run when it
    is shorter), m."""
    m = flown.metrics
    return float(np.sqrt(np.sum(np.square(m.rmse_steady if m.rmse_steady is not None
                                          else m.rmse))))


def _relative_gap(states: np.ndarray, ref: np.ndarray) -> float:
    """``max |x - x_ref| / max(1, max |x_ref|)`` over samples, per state, then over states."""
    scale = np.maximum(1.0, np.abs(ref).max(axis=0))
    return float((np.abs(states - ref).max(axis=0) / scale).max())


def pil_markdown(d: dict[str, Any]) -> str:
    """The study's table and its conditions (README-ready)."""
    mhz = (d["clock_hz"] or 168e6) / 1e6
    ins, cyc = d["instructions"], d["cycles"]
    rows = [f"| instructions per step (exact) | {ins['median']:,.0f} | {ins['p99']:,.0f} "
            f"| {ins['max']:,.0f} |",
            f"| estimated cycles per step | {cyc['median']:,.0f} | {cyc['p99']:,.0f} "
            f"| {cyc['max']:,.0f} |",
            f"| estimated time at {mhz:.0f} MHz [µs] | {cyc['median'] / mhz:,.1f} "
            f"| {cyc['p99'] / mhz:,.1f} | {cyc['max'] / mhz:,.1f} |"]
    if "cycles_flash" in d:
        cf = d["cycles_flash"]
        rows.append(f"| estimated cycles, constants read from flash (every line missing ART) "
                    f"| {cf['median']:,.0f} | {cf['p99']:,.0f} | {cf['max']:,.0f} |")
    s = d["sizes"]
    fits = s["flash"] <= CHIP["flash"] and s["ram"] <= CHIP["sram"]
    gram = "stored" if d["store_gram"] else "not stored"
    what = ("whole flight controller (Kalman filter, state assembly, step and mixer)"
            if d.get("component") == "flight controller" else "step")
    lines = [f"PIL: `{d['scenario']}` ({d['plant']} plant, {d['steps']} steps, "
             f"{d['outcome']}, {d['fallbacks']} steps on a fallback) flown by its generated "
             f"{what}, {d['precision']} precision, Gram "
             f"{gram}, on an emulated Cortex-M4F; built with {d['compiler']}, "
             f"`{' '.join(f for f in d['flags'] if f.startswith(('-m', '-O', '-std')))}` "
             "and the warnings as errors"
             + (f", plus `{' '.join(d['extra_flags'])}`" if d["extra_flags"] else "") + ".", "",
             "| per step | median | p99 | max |", "|---|---:|---:|---:|", *rows, "",
             f"- Flash (text + data): {s['flash']:,} B; RAM: data + bss + stack = "
             f"{s['data']:,} + {s['bss']:,} + {s['stack']:,} = {s['ram']:,} B (stack: measured "
             f"high-water mark). {CHIP['name']} (1 MiB flash, 128 KiB SRAM): "
             f"{'fits' if fits else 'does not fit'}."]
    if "equal_to_host" in d:
        if d["equal_to_host"]:
            lines.append(f"- Outcome equal to the same C on the host ({d['precision']} "
                         "precision, x86-64 gcc, same scenario): inputs and states bit for bit "
                         "over all steps.")
        else:
            lines.append(f"- Outcome NOT equal to the same C on the host: {d['host_outcome']}, "
                         f"largest input gap {d['max_input_gap']}.")
    lines += [f"- {COUNTING}", ""]
    return "\n".join(lines)


def headline_markdown(flights: list[dict[str, Any]]) -> str:
    """One row per PIL flight: outcome, work per step, memory and the host comparisons."""
    mhz = (flights[0]["clock_hz"] or 168e6) / 1e6 if flights else 168.0
    rows = []
    for d in flights:
        ins, cyc, sz = d["instructions"], d["cycles"], d["sizes"]
        py = d.get("python")
        same = ("bit for bit" if d.get("equal_to_host") else
                f"{d['max_state_gap']:.1e}" if d.get("max_state_gap") is not None else "–")
        pyc = (f"{'completes' if py['success'] else 'fails'}, {100 * py['rmse']:.1f} cm"
               if py else "–")
        what = "flight controller" if d.get("component") == "flight controller" else "step"
        rows.append(
            f"| `{d['scenario']}` | {what} | {d['steps']} | "
            f"{'completes' if d['success'] else d['outcome']}, {100 * d['rmse']:.1f} cm | "
            f"{d['suboptimal_steps']} / {d['fallbacks']} | "
            f"{'kept' if d['inputs_within_bounds'] else 'LEFT'} | {ins['median']:,.0f} | "
            f"{ins['p99']:,.0f} | {ins['max']:,.0f} | {cyc['median'] / mhz / 1e3:.3f} | "
            f"{cyc['max'] / mhz / 1e3:.3f} | {sz['flash'] / 1024:.0f} / {sz['ram'] / 1024:.1f} "
            f"| {same} | {pyc} |")
    prec = sorted({d["precision"] for d in flights})
    head = (f"Emulated Cortex-M4F ({', '.join(prec)} precision; exact instruction counts; "
            f"milliseconds are ESTIMATED cycles at {mhz:.0f} MHz from the TRM's timings):")
    return "\n".join([
        head, "",
        "| scenario | on the chip | steps | outcome, steady 3-D RMS error "
        "| not converged / fallbacks | input bounds | instructions median | p99 | max "
        "| est. ms median | est. ms max "
        "| flash / RAM [KiB] | states vs host C | Python loop (double) |",
        "|---|---|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---|---|", *rows, ""])


def _plot(flights: list[dict[str, Any]]) -> Any:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.4))
    for d in flights:
        n = np.asarray(d["counts"])
        ax.semilogy(np.arange(n.size) * d["dt"], n, lw=0.8, label=d["scenario"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("instructions per sample")
    ax.set_title("generated controller on an emulated Cortex-M4F (exact counts)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenarios", nargs="*", default=["paper-circle"], metavar="SCENARIO",
                   help="scenario names (default paper-circle)")
    p.add_argument("--precision", choices=("single", "double"), default="single")
    gram = p.add_mutually_exclusive_group()
    gram.add_argument("--store-gram", dest="store_gram", action="store_true", default=None)
    gram.add_argument("--no-store-gram", dest="store_gram", action="store_false")
    p.add_argument("--flash-reads", action="store_true",
                   help="also count data read from flash (pessimistic cycle figure; slower)")
    p.add_argument("--no-host-check", action="store_true",
                   help="do not fly the same C on the host for the comparison")
    p.add_argument("--python-check", action="store_true",
                   help="also fly the Python closed loop (double precision) and compare")
    p.add_argument("--extra-cflag", action="append", default=[], metavar="FLAG",
                   help="append a flag to the target build (repeatable; reported with the "
                        "figures)")


def _run(args: argparse.Namespace, progress: Progress) -> Results:
    cfgs = [load_scenario(name, settings=args.set) for name in args.scenarios]
    flights = []
    for cfg in cfgs:
        progress.message(f"pil: {cfg['name']} on the emulated Cortex-M4F")
        d = pil_study(cfg, precision=args.precision, store_gram=args.store_gram,
                      flash_reads=args.flash_reads, host_check=not args.no_host_check,
                      python_check=args.python_check, extra_flags=tuple(args.extra_cflag),
                      progress=progress.steps)
        d["dt"] = float(cfg["controller"]["dt"])
        flights.append(d)
    head = headline_markdown(flights)
    md = "\n".join([head, *(pil_markdown(d) for d in flights)])
    failed = tuple(d["scenario"] for d in flights
                   if not d["success"] or not d.get("equal_to_host", True)
                   or not d["inputs_within_bounds"]
                   or not d.get("python", {}).get("success", True))
    return Results(text=md, files={"pil.md": md, "headline.md": head,
                                   "pil.json": json.dumps({"flights": flights}) + "\n"},
                   figures={"pil_instructions.png": lambda: _plot(flights)}, failed=failed)


FLIGHTS = ("paper-circle", "realistic-circle", "realistic-fast-circle",
           "realistic-figure-eight", "gusty-hover")
"""The published PIL flights: the paper's design (its step) and the realistic robust design
(the whole flight controller) on the four scenarios of its targets, at their full durations."""

STUDY = Study(
    name="pil", help="fly scenarios with their generated controller on an emulated Cortex-M4F",
    description="Processor-in-the-loop: each scenario's generated C (the step, or the whole "
                "flight controller when the scenario has a state provider) cross-compiled for "
                "a Cortex-M4F and run by unicorn in the closed loop; exact instructions per "
                "sample, the cycle estimate, flash/RAM, and whether the outcome equals the "
                "same C's on the host (and, with --python-check, the Python loop's); writes "
                "pil.md, headline.md, pil.json and pil_instructions.png.",
    add_arguments=_arguments, run=_run,
    published=(Published(args=(*FLIGHTS, "--python-check"), out="flights"),),
    readme_blocks={"embedded": "flights/headline.md"},
    slow=True)
"""The study: ``lagmpc pil``."""

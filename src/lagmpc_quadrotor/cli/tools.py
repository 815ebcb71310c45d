"""``lagmpc codegen``: the C code of a scenario's online step."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ._common import EXIT_RUN_FAILED, _err

__all__ = ["add_codegen"]


def cmd_codegen(args: argparse.Namespace) -> int:
    from lagmpc.codegen import (
        BuildError,
        build_executable,
        build_shared,
        generate,
        generate_flight,
    )

    from ..scenarios import ConfigError, build, load_scenario
    from ..scenarios.build import flight_controller

    if args.scenario is None and args.config is None:
        return _err("give a SCENARIO or --config FILE")
    try:
        cfg = load_scenario(args.scenario or "paper-circle", config_file=args.config,
                            settings=args.set)
    except ConfigError as exc:
        return _err(str(exc))
    try:
        # the generator reads the design, not a step: no numba kernel to compile for it
        ctrl = build({**cfg, "controller": {**cfg["controller"], "backend": "reference"}})[0]
        if hasattr(ctrl, "provider"):  # estimator, lag or delay states: the whole controller
            flight = flight_controller(cfg, mixer=args.mixer)
            ctrl = flight.controller  # (the step the target build emulates)
            code = generate_flight(flight, args.out, precision=args.precision,
                                   prefix=args.prefix, store_gram=args.store_gram,
                                   max_changes=args.max_changes)
        elif hasattr(ctrl, "qp"):
            if args.mixer:
                return _err("--mixer needs a whole flight controller (a scenario with an "
                            "estimator or an actuator-aware design)")
            code = generate(ctrl, args.out, precision=args.precision, prefix=args.prefix,
                            store_gram=args.store_gram, max_changes=args.max_changes)
        else:
            return _err(f"controller.kind = {cfg['controller']['kind']!r} has no online QP to "
                        "generate (use kind = 'laguerre')")
    except ValueError as exc:
        return _err(str(exc))
    print(f"wrote {', '.join(p.name for p in code.files.values())} to {code.out_dir}")
    print(f"constant data {code.data_bytes} B + workspace {code.workspace_bytes} B = "
          f"{code.total_bytes} B ({code.total_bytes / 1024:.1f} KiB), {code.precision} "
          f"precision, Gram matrix {'stored' if code.store_gram else 'not stored'}")
    if args.build:
        try:
            paths = [build_shared(code), build_executable(code, "example"),
                     build_executable(code, "bench")]
        except BuildError as exc:
            print(f"lagmpc: error: {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        print("built " + ", ".join(str(p) for p in paths))
    if args.target is not None:
        return _target_build(ctrl, code, args.target)
    return 0


def _target_build(ctrl: Any, code: Any, target: str) -> int:
    """``--target``: cross-compile with the firmware, print the ELF's sizes and (emulated
    targets) the stack's high-water mark over the example's loop."""
    from lagmpc.codegen import BuildError, build_target

    try:
        fw = build_target(code, target)
    except BuildError as exc:
        print(f"lagmpc: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    s = fw.sizes
    print(f"built {fw.elf} for {target} with {fw.compiler}: {' '.join(fw.flags)}")
    print(f"text {s.text} B, data {s.data} B, bss {s.bss} B: flash (text + data) {s.flash} B, "
          f"static RAM (data + bss) {s.static_ram} B")
    if not fw.target.bare_metal:
        return 0
    try:
        from lagmpc.codegen import PILController
        from lagmpc.codegen.embedded.pil import example_loop

        pil = PILController(ctrl, precision=code.precision, store_gram=code.store_gram,
                            target=target, prefix=code.prefix, firmware=fw)
        example_loop(pil, 50)
    except ImportError as exc:
        print(f"stack not measured: {exc}")
        return 0
    n = pil.instruction_counts
    print(f"stack high-water mark {pil.stack_bytes} B (measured under unicorn over the "
          f"example's 50 steps): RAM (data + bss + stack) {fw.ram_bytes(pil.stack_bytes)} B; "
          f"instructions per step median {int(np.median(n))}, max {int(n.max())} (exact)")
    return 0


def add_codegen(sub: Any) -> None:
    """Register ``lagmpc codegen``."""
    cg = sub.add_parser("codegen", help="generate the C99 code of a scenario's online step",
                        description="Write a self-contained C99 library (header, step, data, "
                                    "README, example main.c, replay harness) of the scenario's "
                                    "controller step.")
    cg.add_argument("scenario", nargs="?",
                    help="scenario name (see 'lagmpc scenarios'; with only --config, the file "
                         "applies on top of paper-circle)")
    cg.add_argument("--config", metavar="FILE.toml", help="TOML file overriding the scenario")
    cg.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override one key (repeatable)")
    cg.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cg.add_argument("--precision", choices=("double", "single"), default="double")
    cg.add_argument("--prefix", default="lagmpc", help="C identifier prefix (default lagmpc)")
    gram = cg.add_mutually_exclusive_group()
    gram.add_argument("--store-gram", dest="store_gram", action="store_true", default=None,
                      help="store the Gram matrix (default in double precision)")
    gram.add_argument("--no-store-gram", dest="store_gram", action="store_false",
                      help="recompute Gram products from the rows (default in single)")
    cg.add_argument("--max-changes", type=int, default=None, metavar="N",
                    help="cap on the active-set changes of one step (bounded work; default "
                         "none that an exact solve meets)")
    cg.add_argument("--mixer", action="store_true",
                    help="also generate the frame's mixer: rotor-speed commands (rpm) from the "
                         "thrust and torques (a whole flight controller only)")
    cg.add_argument("--build", action="store_true",
                    help="also compile the shared library, the example and the harness")
    cg.add_argument("--target", choices=("cortex-m4f", "cortex-m7", "host"), default=None,
                    help="also build for a target: a Cortex-M with arm-none-eabi-gcc and a "
                         "bare-metal firmware (flash, RAM and the measured stack), or the host "
                         "compiler with the same flags")
    cg.set_defaults(func=cmd_codegen)

"""``lagmpc codegen``: the C code of a scenario's online step."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ._common import EXIT_RUN_FAILED, _err

__all__ = ["add_codegen"]


def cmd_codegen(args: argparse.Namespace) -> int:
    from lagmpc.codegen import BuildError, build_executable, build_shared, generate

    from ..scenarios import ConfigError, build, load_scenario

    if args.scenario is None and args.config is None:
        return _err("give a SCENARIO or --config FILE")
    try:
        cfg = load_scenario(args.scenario or "paper-circle", config_file=args.config,
                            settings=args.set)
    except ConfigError as exc:
        return _err(str(exc))
    # the generator reads the design, not a step: no numba kernel to compile for it
    ctrl = build({**cfg, "controller": {**cfg["controller"], "backend": "reference"}})[0]
    if not hasattr(ctrl, "qp"):
        return _err(f"controller.kind = {cfg['controller']['kind']!r} has no online QP to "
                    "generate (use kind = 'laguerre')")
    try:
        code = generate(ctrl, args.out, precision=args.precision, prefix=args.prefix,
                        store_gram=args.store_gram)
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
    cg.add_argument("--build", action="store_true",
                    help="also compile the shared library, the example and the harness")
    cg.set_defaults(func=cmd_codegen)

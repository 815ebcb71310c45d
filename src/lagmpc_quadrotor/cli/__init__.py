"""``lagmpc`` command line: reproduce, simulate, scenarios (and more as they are added).

Exit codes:

* 0 -- success (also when the reader of stdout closes the pipe early, e.g. ``| head``);
* 1 -- a run did not complete: it diverged, became non-finite, or a QP failed with
  ``controller.on_failure = 'raise'``;
* 2 -- bad usage or configuration (at load or build time, or an unusable output location),
  with one line on stderr saying what to change;
* 130 -- interrupted (Ctrl-C).

Output locations (``--out``, ``--plots``) are checked and created before any simulation;
files are written to a temporary directory and moved into place only when all succeeded.
Progress goes to stderr: message lines unless ``-q``, and a progress bar when stderr is a
terminal and ``tqdm`` is installed (the ``cli`` extra). Unless ``-q``, one line on stderr
says when numba compiles the kernels (the first run on a machine; they are cached).
``--json`` keeps stdout one JSON object (``null`` for a metric that cannot be computed,
never NaN).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from lagmpc import __version__

from ..studies import studies
from . import campaign_commands, simulate, tools
from ._common import (
    EXIT_CONFIG,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    _err,
    _OutputError,
    _Progress,  # noqa: F401  (re-exported for the tests)
    _remove_if_empty,
)
from .study_commands import add_study

__all__ = ["EXIT_CONFIG", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_RUN_FAILED", "build_parser",
           "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    p = argparse.ArgumentParser(
        prog="lagmpc", description="Laguerre-function MPC for quadrotor reference tracking.")
    p.add_argument("--version", action="version", version=f"lagmpc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    study = {s.name: s for s in studies()}
    add_study(sub, study["reproduce"])
    simulate.add_simulate(sub)
    for name in ("report", "rotorpy-baseline", "margins", "robustness", "robust-tune", "stress"):
        add_study(sub, study[name])
    simulate.add_scenarios(sub)
    campaign_commands.add_parsers(sub)
    add_study(sub, study["bench"])
    tools.add_codegen(sub)
    add_study(sub, study["codegen-bench"])
    add_study(sub, study["chip-bench"])
    add_study(sub, study["pil"])
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lagmpc`` command; returns the exit code (see the module doc)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.created = []
    code = EXIT_CONFIG
    try:
        code = _run_command(args)
    finally:
        if code != EXIT_OK:
            _remove_if_empty(args.created)
    return code


def _run_command(args: argparse.Namespace) -> int:
    """Run the sub-command, turning every expected failure into a message and exit code."""
    from lagmpc.codegen.build import BuildError
    from lagmpc.control.types import QPFailureError
    from lagmpc.jit import compile_notices

    from ..scenarios import ConfigError

    quiet = bool(getattr(args, "quiet", False))
    try:
        with compile_notices(_silent if quiet else _notice):
            code = int(args.func(args))
        sys.stdout.flush()
        return code
    except (ConfigError, _OutputError) as exc:
        return _err(str(exc))
    except QPFailureError as exc:
        print(f"lagmpc: error: the run stopped: {exc}, and controller.on_failure = 'raise' "
              "stops at the first failed QP (use 'active-set', 'hold' or 'clip' to continue)",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    except BuildError as exc:  # generated C that a (cross) compiler refused, or no compiler
        print(f"lagmpc: error: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    except MemoryError:
        return _err("out of memory: lower controller.Np, controller.N, the constraint "
                    "instants or duration / controller.dt")
    except KeyboardInterrupt:
        print("lagmpc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader closed stdout (e.g. `| head`): stop quietly. Point stdout at devnull so
        # that the interpreter's final flush does not report the broken pipe again.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return EXIT_OK



def _notice(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _silent(msg: str) -> None:
    pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

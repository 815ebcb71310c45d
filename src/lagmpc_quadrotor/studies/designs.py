"""The controller designs the studies publish, as settings over a scenario (one home).

* :data:`PAPER` -- the seed paper's Table 2 (dt 0.1 s, Np 100, N 10, a 0.5, r_u 0.1), with no
  model of the motors or the delay;
* :data:`FAST` -- the fast-rate design (dt 0.02 s, Np 250, N 10, a 0.9, r_u 1, 25 constraint
  instants), whose actuator-aware form predicts the motor lag and one sample of delay;
* :data:`ROBUST` -- the ``(N, a)`` of the fast-rate aware design selected by ``lagmpc
  robust-tune`` (:mod:`.robust_tuning`); the realistic scenario files fly it (tests check the
  files against the published selection).

:data:`MARGIN_DESIGNS` are the rows of ``lagmpc margins`` (on ``paper-circle``),
:data:`ROBUSTNESS_DESIGNS` those of ``lagmpc robustness`` (on the realistic scenarios).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["FAST", "MARGIN_DESIGNS", "PAPER", "ROBUST", "ROBUSTNESS_DESIGNS", "reference_step"]

PAPER = ["controller.dt=0.1", "controller.Np=100", "controller.N=10", "controller.a=0.5",
         "controller.r_u=0.1", "controller.alpha=1.0", "controller.actuator_aware=false",
         "controller.delay_steps=0"]
"""Table 2 of the seed paper (settings over a scenario)."""
FAST = ["controller.dt=0.02", "controller.Np=250", "controller.N=10", "controller.a=0.9",
        "controller.r_u=1.0", "controller.alpha=1.0", "controller.constraint_instants=25"]
"""The fast-rate design (without its actuator model)."""
ROBUST = (6, 0.9)
"""``(N, a)`` of the fast-rate aware design selected by ``lagmpc robust-tune``."""

MARGIN_DESIGNS: dict[str, list[str]] = {
    "paper": PAPER,
    "aware": [*PAPER[:-2], "controller.actuator_aware=true", "controller.delay_steps=0"],
    "aware-delay1": [*PAPER[:-2], "controller.actuator_aware=true", "controller.delay_steps=1"],
    "fast": [*FAST, "controller.actuator_aware=false", "controller.delay_steps=0"],
    "fast-aware-delay1": [*FAST, "controller.actuator_aware=true", "controller.delay_steps=1"],
    "robust-aware-delay1": [*FAST, "controller.actuator_aware=true", "controller.delay_steps=1",
                            f"controller.N={ROBUST[0]}", f"controller.a={ROBUST[1]}"],
}
"""Rows of the margin table: settings applied to ``paper-circle``."""

_ROBUST = [*FAST, "controller.actuator_aware=true", "controller.delay_steps=1",
           "controller.solver='active-set'", f"controller.N={ROBUST[0]}",
           f"controller.a={ROBUST[1]}"]
ROBUSTNESS_DESIGNS: dict[str, list[str]] = {
    "paper": [*PAPER, "controller.solver='active-set'", "controller.constraint_instants=10"],
    "aware (dt 0.1, d 1)": [*PAPER[:-2], "controller.actuator_aware=true",
                            "controller.delay_steps=1", "controller.solver='active-set'",
                            "controller.constraint_instants=10"],
    "fast-rate aware (dt 0.02, d 1)": [*FAST, "controller.actuator_aware=true",
                                       "controller.delay_steps=1",
                                       "controller.solver='active-set'"],
    f"fast-rate robust (N {ROBUST[0]}, a {ROBUST[1]:g})": _ROBUST,
    "fast-rate robust + preview": [*_ROBUST, "controller.preview=true"],
}
"""Designs of the robustness table: the paper's Table 2; aware at the paper's rate; fast-rate
aware with ``N = 10, a = 0.9``; the fast-rate aware design with ``N`` and ``a`` selected by
``lagmpc robust-tune`` (on other seeds than the scenario files'), in set-point and in preview
mode."""


def reference_step(cfg: dict[str, Any], settings: Sequence[str] = ()) -> dict[str, Any]:
    """``cfg`` flying the reference step (``controller.backend = 'reference'``) unless
    ``settings`` choose a backend: the published tables do not depend on whether numba is
    installed. The compiled step agrees with the reference to rounding at every step, but a
    closed loop near its limit amplifies a 1e-12 difference into a visibly different
    trajectory (rows of the robustness table do); the command-line default of ``simulate``, the
    campaigns and ``robust-tune`` stays the compiled step (the published selection is run
    with the reference step set), and the stress study's designs choose the compiled step
    themselves."""
    if cfg["controller"]["kind"] != "laguerre" or any(
            str(s).split("=", 1)[0].strip() == "controller.backend" for s in settings):
        return cfg
    return {**cfg, "controller": {**cfg["controller"], "backend": "reference"}}

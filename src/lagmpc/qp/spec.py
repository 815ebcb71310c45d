"""What the QP solvers of the three implementations agree on: codes, tolerances and caps.

The reference solvers (:mod:`lagmpc.qp`), their numba kernels and the generated C
(:mod:`lagmpc.codegen`) read every value below from here; the C generator renders them as
``#define`` lines, and a test compiles a probe that prints the C values back (see
:mod:`lagmpc.control.step_spec` for the step's own codes and layouts).

Codes
-----
The active-set methods (Goldfarb-Idnani ``gi_solve`` and the warm-started dual active-set
method) return :data:`GI_OPTIMAL`, :data:`GI_INFEASIBLE` (a Farkas certificate), or
:data:`GI_MAX_ITER` (the iteration cap); the dual active-set method also
:data:`DASET_NUMERICAL` (its primal certificate failed: the caller falls back to
Goldfarb-Idnani), and the generated Goldfarb-Idnani :data:`GI_NUMERICAL` (a NaN step length).

Tolerances
----------
:data:`DOUBLE` and :data:`SINGLE` hold the values of each floating-point type. In double
precision they are those of the Python and numba solvers; in single precision the violation
tolerance is 8 float epsilons relative to ``1 + max|w| + max|g|`` (the rounding level of a
slack ``g_i - G_i xi`` with a small margin: on the tight quadrotor design 2.5 and 8 epsilons
fly, 25 do not, as loose acceptance there ends in spurious "infeasible" verdicts), the
dependence test ``||z||^2 <= (~80 eps)^2``, and the dual active-set method's rounding-level
tests 64 float epsilons.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jit import njit_inner

__all__ = [
    "CYCLE_TOL",
    "DASET_NUMERICAL",
    "DOUBLE",
    "GI_INFEASIBLE",
    "GI_MAX_ITER",
    "GI_NUMERICAL",
    "GI_OPTIMAL",
    "GI_RECENTRES",
    "GI_SCREEN",
    "PIVOT_TOL",
    "REFACTOR_EVERY",
    "SINGLE",
    "Tolerances",
    "exact_iteration_cap",
    "exact_tolerance",
    "tolerances",
]

GI_OPTIMAL = 0
"""An active-set method's optimum (KKT conditions met to its tolerance)."""
GI_INFEASIBLE = 2
"""An active-set method proved the constraints infeasible (Farkas certificate)."""
GI_MAX_ITER = 3
"""An active-set method reached its iteration cap (:func:`exact_iteration_cap`)."""
GI_NUMERICAL = 5
"""Goldfarb-Idnani met a NaN step length (a rounding breakdown of its factor, not a proof of
infeasibility); used by the generated C, whose single-precision arithmetic can produce one."""
DASET_NUMERICAL = 4
"""The dual active-set method's primal certificate failed (nearly dependent rows, NaN or
``-inf`` data): the caller falls back to Goldfarb-Idnani."""

GI_SCREEN = 1.0
"""Screening margin of the generated Goldfarb-Idnani without the Gram matrix (E-norm units of
the scaled slacks): the rows whose slack at the start exceeds the distance to the start
point by more than this are left out until the distance certifies them or they are needed."""
GI_RECENTRES = 2
"""With a cap on active-set changes (bounded work, ``generate(max_changes=...)``): the passes
over every row after the first that the generated Goldfarb-Idnani on the signals makes in
one solve (when the distance it moved no longer certifies the rows left out, the screening
centre moves to the iterate); past them the solve stops as at the cap (the last iterate,
dual feasible, is applied projected). Without a cap the passes are not limited."""
PIVOT_TOL = 1e-3
"""Below this smallest pivot of the dual active-set method's final factor (nearly dependent
active rows: slacks computed through the Gram matrix lose accuracy in proportion to the
multipliers) the solution's slacks are recomputed from the rows before it is accepted."""
REFACTOR_EVERY = 200
"""Factor updates after which the dual active-set method rebuilds ``L D L^T`` of its working
set (so that rounding cannot accumulate over a long run)."""
CYCLE_TOL = 10
"""Dual-feasible points without progress of the dual objective before the dual active-set
method switches from the most-violated rule to Bland's rule (lowest violated index)."""


@dataclass(frozen=True)
class Tolerances:
    """The rounding-dependent tolerances of one floating-point type.

    Attributes
    ----------
    eps64 : float
        64 machine epsilons: the rounding level of a scaled slack (Hildreth's KKT floor).
    gi_rel : float
        Violation tolerance of the active-set methods relative to ``1 + max|w| + max|g|``
        (:func:`exact_tolerance`).
    gi_dep : float
        Goldfarb-Idnani: a constraint whose step direction has ``||z||^2`` below this is
        linearly dependent on the active ones (pure dual step).
    gi_ratio : float
        Goldfarb-Idnani, pure dual step: coefficients ``r_j`` of the dependent constraint on
        the active ones up to ``gi_ratio max|r|`` are taken as zero (their rounding, about
        ``eps`` times the conditioning of the active rows: 1e-8 covers 4e7 in double
        precision, ~1e-10 was measured on a pinned input with multipliers of 1e6; a genuine
        coefficient that small would need a multiplier of ``1e8 u_j``).
    da_sing : float
        Dual active-set method: a new ``L D L^T`` pivot below this (the squared sine of the
        angle between the added unit row and the span of the working rows) counts as linear
        dependence. DAQP's default is 3.7e-11; the rounding error of ``D = 1 - l^T D l`` is
        ``O(1e-16 cond(Hs_WW))``.
    da_p : float
        Dual active-set method: entries of a (dimensionless) null vector above ``-da_p`` do
        not block its pure dual step.
    da_cycle_rel : float
        Dual active-set method: relative decrease of the dual objective that counts as
        progress (see :data:`CYCLE_TOL`).
    """

    eps64: float
    gi_rel: float
    gi_dep: float
    gi_ratio: float
    da_sing: float
    da_p: float
    da_cycle_rel: float


_EPS32 = float(np.finfo(np.float32).eps)
DOUBLE = Tolerances(eps64=64.0 * float(np.finfo(np.float64).eps), gi_rel=1e-12, gi_dep=1e-20,
                    gi_ratio=1e-8, da_sing=1e-11, da_p=1e-12, da_cycle_rel=1e-14)
"""The tolerances of the double-precision solvers (Python, numba and C)."""
SINGLE = Tolerances(eps64=64.0 * _EPS32, gi_rel=8.0 * _EPS32, gi_dep=1e-10,
                    gi_ratio=1e3 * _EPS32, da_sing=64.0 * _EPS32, da_p=64.0 * _EPS32,
                    da_cycle_rel=64.0 * _EPS32)
"""The tolerances of the single-precision generated C."""


def tolerances(precision: str) -> Tolerances:
    """:data:`DOUBLE` for ``"double"``, :data:`SINGLE` for ``"single"``.

    Raises
    ------
    ValueError
        For any other precision.
    """
    if precision == "double":
        return DOUBLE
    if precision == "single":
        return SINGLE
    raise ValueError(f"Parameter precision must be 'double' or 'single', got {precision!r}")


_GI_REL = DOUBLE.gi_rel


@njit_inner
def exact_tolerance(a: float, b: float = 0.0) -> float:
    """Violation tolerance of the double-precision active-set methods for data of magnitudes
    ``a`` and ``b`` (e.g. ``max|w|`` and ``max|g|``): ``gi_rel (1 + a + b)``."""
    return _GI_REL * (1.0 + a + b)


@njit_inner
def exact_iteration_cap(n: int, m: int) -> int:
    """Cap on the active-set changes of one exact solve with ``n`` variables and ``m`` rows:
    ``10 (n + m)``."""
    return 10 * (n + m)

"""The studies: each one a configuration in and a results folder out (:mod:`.base`).

====================  =====================================================================
``reproduce``         the seed paper's experiments and its Table 3 (:mod:`.reproduce`)
``report``            constrained MPC against clipped baselines where limits bind
                      (:mod:`.report`)
``margins``           spectral radius of each design against motor lag (:mod:`.lag_margins`)
``robustness``        each design on the realistic scenarios (:mod:`.robustness`)
``robust-tune``       selection of the robust design's ``N`` and ``a`` (:mod:`.robust_tuning`)
``rotorpy-baseline``  RotorPy's SE3Control beside our designs, in RotorPy
                      (:mod:`.rotorpy_baseline`)
``stress``            disturbance sweeps, delay margin, speed sweep against the baselines
                      (:mod:`.stress`)
``bench``             the online step against the peer QP solvers (:mod:`.bench`)
``codegen-bench``     the generated C step against DAQP (:mod:`.bench`)
``chip-bench``        the generated step and DAQP on the same emulated chip (:mod:`.bench`)
``pil``               scenarios flown by their generated controller on an emulated
                      Cortex-M4F (:mod:`.pil`)
====================  =====================================================================

The published designs they share are in :mod:`.designs`.
"""

from __future__ import annotations

from .base import Results, Study, write_results

__all__ = ["Results", "Study", "studies", "write_results"]


def studies() -> tuple[Study, ...]:
    """Every study, in the order of ``lagmpc --help``."""
    from . import (
        bench,
        lag_margins,
        pil,
        report,
        reproduce,
        robust_tuning,
        robustness,
        rotorpy_baseline,
        stress,
    )

    return (reproduce.STUDY, report.STUDY, rotorpy_baseline.STUDY, lag_margins.STUDY,
            robustness.STUDY, robust_tuning.STUDY, stress.STUDY, bench.BENCH,
            bench.CODEGEN_BENCH, bench.CHIP_BENCH, pil.STUDY)

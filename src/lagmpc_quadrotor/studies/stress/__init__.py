"""``lagmpc stress``: the disturbance sweeps of the adaptive-control benchmarks, a delay margin
and a speed sweep, flown in RotorPy against the baselines quadrotor people compare.

The protocol re-implements, from its description, the one of the RotorPy-based benchmark
AdaptiveQuadBench (arXiv 2510.03471): trials from rest with the rotors stopped on hover, on a
circle already moving at 2.5 m/s and on seeded random minimum-jerk references, scored by
success and by the RMSE over the whole trial. It sweeps each disturbance over an intensity
axis and adds what the benchmark has not: a delay margin and a speed sweep. Where it differs
from the benchmark is stated in ``docs/site/results/stress.md``.

====================  ==========================================================================
:mod:`.vehicle`       the benchmark's 0.826 kg vehicle, as RotorPy's and as our parameters
:mod:`.references`    hover, the benchmark circle, minimum-jerk, ramped circle and lemniscate
:mod:`.disturbances`  pulse timing, pulsed force and torque, mean wind + Dryden gusts
:mod:`.protocol`      experiments, intensity axes (full and quick), the seeded trial set-up
:mod:`.controllers`   the baselines and our published designs as RotorPy controllers
:mod:`.metrics`       success, whole-trial and steady RMSE, tilt, effort, model error
:mod:`.trial`         one trial flown in RotorPy; the campaign runner
:mod:`.campaign`      the protocol's campaigns (sweeps, speed, tilt at the baseline's peak)
:mod:`.summary`       per-point statistics, frontiers, delay margins
:mod:`.targets`       the study's targets, evaluated
:mod:`.tables`        markdown; :mod:`.headline` the README's table
:mod:`.figures`       the figures; :mod:`.study` the ``Study``
====================  ==========================================================================
"""

from .study import STUDY

__all__ = ["STUDY"]

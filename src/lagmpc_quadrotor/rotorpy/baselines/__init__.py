"""The baseline controllers quadrotor papers compare against, for RotorPy.

Each was written from its paper (not from another project's code) and has RotorPy's
controller interface, ``update(t, state, flat_output) -> dict`` with the keys of RotorPy's
``SE3Control`` (``cmd_motor_speeds`` from the controller's own mixer, ``cmd_thrust``,
``cmd_moment``, ...). They depend on numpy and scipy only; they keep state, so call
``reset()`` between flights. Time steps come from successive ``t``.

====================================  =========================================================
:class:`GeometricController`          Lee, Leok, McClamroch, CDC 2010: geometric tracking on
                                      SE(3); ``attitude_update`` is the paper's
                                      attitude-controlled flight mode
:class:`GeometricIntegralController`  Goodarzi, Lee, Lee, JDSMC 2015: the adaptive terms with
                                      ``W = I`` (integral action on ``e_v + c1 e_x`` and
                                      ``e_W + c2 e_R``), projection
:class:`INDIController`               Smeur, Chu, de Croon, JGCD 2016: INDI attitude loop, angular
                                      acceleration from the filtered gyro and filtered rotor speeds,
                                      under Lee's position loop
:class:`L1GeometricController`        Wu et al. 2023 ("L1Quad"): predictor on ``[v, W]``,
                                      piecewise-constant adaptation, low-pass, on Lee's controller
====================================  =========================================================

Frames: RotorPy's (world z up, FLU body, quaternion ``[i, j, k, w]``). Lee and Goodarzi write
z down; the port flips the sign of ``e3`` in the force law (:mod:`.geometric`).

Default gains are the AdaptiveQuadBench benchmark's (arXiv 2510.03471), tuned there for its
0.826 kg vehicle and rescaled by mass and inertia for another vehicle
(:meth:`GeometricGains.benchmark`); on that vehicle they are its values.
"""

from ._common import GRAVITY, VehicleModel, command_dict, read_flat, read_state
from .filters import SecondOrderLowPass, first_order_coefficient
from .geometric import (
    BENCH_INERTIA,
    BENCH_MASS,
    GeometricController,
    GeometricGains,
    PositionCommand,
    attitude_terms,
    position_loop,
)
from .indi import INDIController
from .integral import GeometricIntegralController, c1_bound, c2_bound, project
from .l1 import L1GeometricController, L1Params

__all__ = [
    "BENCH_INERTIA",
    "BENCH_MASS",
    "GRAVITY",
    "GeometricController",
    "GeometricGains",
    "GeometricIntegralController",
    "INDIController",
    "L1GeometricController",
    "L1Params",
    "PositionCommand",
    "SecondOrderLowPass",
    "VehicleModel",
    "attitude_terms",
    "c1_bound",
    "c2_bound",
    "command_dict",
    "first_order_coefficient",
    "position_loop",
    "project",
    "read_flat",
    "read_state",
]

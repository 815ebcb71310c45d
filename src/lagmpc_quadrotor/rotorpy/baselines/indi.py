"""INDI attitude control (Smeur, Chu, de Croon, JGCD 2016) under Lee's position loop.

* Outer loop: Lee's geometric position loop (:func:`~.geometric.position_loop`) gives the
  collective thrust ``f`` and the attitude command ``Rc, Wc, Wc'``.
* Attitude loop: a geometric PD in angular-acceleration form,
  ``nu = -kp e_R - kd e_W + (R^T Rc Wc' - hat(W) R^T Rc Wc)`` (rad/s^2).
* INDI: the body rates and the *squared* rotor speeds pass through the same second-order
  filter (so they stay synchronised); the filter's derivative state is the angular
  acceleration ``W'_f``. With the control effectiveness ``G = k_eta`` times the moment rows of
  the allocation (N m per (rad/s)^2), the increment is ``G d(w^2) = J (nu - W'_f)``, i.e.
  ``M = G w_f^2 + J (nu - W'_f)``. ``[f, M]`` is then allocated to rotor speeds exactly.

Deviations from the paper, stated: the thrust is commanded directly (Smeur 2016 controls the
attitude only); no ``G2`` rotor-inertia term (RotorPy models no rotor inertia); no online
effectiveness adaptation (``G`` is fixed from ``k_eta``, ``k_m`` and the rotor positions); the
filter is on ``w^2`` rather than ``w``, so ``G w_f^2`` is exactly the filtered moment.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lagmpc.validation import FloatArray

from ._common import command_dict, read_state
from ._so3 import as_vec3
from .filters import SecondOrderLowPass
from .geometric import GeometricController, GeometricGains, attitude_terms, position_loop

__all__ = ["INDIController"]


class INDIController(GeometricController):
    """Incremental nonlinear dynamic inversion of the attitude, with a geometric outer loop.

    Parameters
    ----------
    quad_params : mapping
        The RotorPy vehicle the controller believes.
    kp_pos, kd_pos : array_like, shape (3,)
        Mass-normalised position gains, 1/s^2 and 1/s (default: the benchmark's INDI outer
        loop, RotorPy's ``SE3Control`` gains ``[6.5, 6.5, 15]`` and ``[4, 4, 9]``).
    kp_att, kd_att : float or array_like, shape (3,)
        Attitude gains in angular-acceleration form, 1/s^2 and 1/s (default the benchmark's
        544 and 46.64).
    filter_wn, filter_zeta : float
        The second-order filter, default 50 rad/s and 0.55.

    Notes
    -----
    Reads ``state['rotor_speeds']`` (rad/s), which RotorPy's state provides (the telemetry;
    with the stress protocol's motor noise it is the noisy speed).
    """

    def __init__(self, quad_params: Mapping[str, Any], *, kp_pos: Any = (6.5, 6.5, 15.0),
                 kd_pos: Any = (4.0, 4.0, 9.0), kp_att: Any = 544.0, kd_att: Any = 46.64,
                 filter_wn: float = 50.0, filter_zeta: float = 0.55) -> None:
        self.filter = SecondOrderLowPass(filter_wn, filter_zeta)
        super().__init__(quad_params, gains=GeometricGains(0.0, 0.0, 0.0, 0.0))
        m = self.model.mass
        kp, kd = as_vec3(kp_pos, "kp_pos"), as_vec3(kd_pos, "kd_pos")
        self.kp_att, self.kd_att = as_vec3(kp_att, "kp_att"), as_vec3(kd_att, "kd_att")
        for name, v in (("kp_pos", kp), ("kd_pos", kd), ("kp_att", self.kp_att),
                        ("kd_att", self.kd_att)):
            if np.any(v < 0):
                raise ValueError(f"Parameter {name} must be >= 0, got {v.tolist()}")
        self.gains = GeometricGains(m * kp, m * kd, 0.0, 0.0)
        self.G = self.model.k_eta * self.model.f_to_TM[1:, :]
        """Moment effectiveness of squared rotor speeds, N m/(rad/s)^2, shape (3, 4)."""

    def reset(self) -> None:
        """Forget the time and the filter state."""
        super().reset()
        self.filter.reset()

    def incremental_moment(self, nu: FloatArray, w_dot_f: FloatArray, speeds_sq_f: FloatArray
                           ) -> FloatArray:
        """The INDI moment ``G w_f^2 + J (nu - W'_f)``, N m, shape (3,).

        Parameters
        ----------
        nu : ndarray, shape (3,)
            Desired angular acceleration, rad/s^2.
        w_dot_f : ndarray, shape (3,)
            Filtered angular acceleration, rad/s^2.
        speeds_sq_f : ndarray, shape (4,)
            Filtered squared rotor speeds, (rad/s)^2.
        """
        return self.G @ speeds_sq_f + self.model.inertia @ (nu - w_dot_f)

    def update(self, t: float, state: Mapping[str, Any], flat_output: Mapping[str, Any]
               ) -> dict[str, Any]:
        """The command (see :meth:`GeometricController.update`).

        Raises
        ------
        ValueError
            ``state`` without 4 finite ``rotor_speeds``.
        """
        dt = self._step_dt(t)
        x, v, R, w = read_state(state)
        if "rotor_speeds" not in state:
            raise ValueError("Parameter state must contain 'rotor_speeds' (rad/s) for INDI")
        rs = np.asarray(state["rotor_speeds"], dtype=float)
        if rs.shape != (4,) or not np.all(np.isfinite(rs)):
            raise ValueError(f"Parameter state['rotor_speeds'] must be 4 finite values, got {rs}")
        y, y_dot = self.filter.step(np.concatenate([w, rs * rs]), dt)
        w_dot_f, speeds_sq_f = y_dot[:3], y[3:]
        pos = position_loop(self.model, self.gains, x, v, R, w, flat_output, np.zeros(3))
        eR, eW, psi, acc_ff = attitude_terms(R, w, pos.Rc, pos.Wc, pos.Wc_dot)
        nu = -self.kp_att * eR - self.kd_att * eW + acc_ff
        M = self.incremental_moment(nu, w_dot_f, speeds_sq_f)
        self.last = {"eR": eR, "eW": eW, "psi": psi, "nu": nu, "w_dot_f": w_dot_f,
                     "speeds_sq_f": speeds_sq_f, "position": pos}
        return command_dict(self.model, pos.f, M, pos.Rc, pos.Wc,
                            np.asarray(flat_output["x_dot"]), pos.A / self.model.mass)

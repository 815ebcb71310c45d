"""Limits on what a configuration may ask for, and the checks between settings done once
when a scenario is loaded: each refusal says what to change."""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lagmpc.laguerre import LaguerreBasis

from .schema import DEFAULTS, ConfigError

__all__ = ["HILDRETH_WORK_CAP", "MAX_CONFIG_BYTES", "MAX_MOVE_GROWTH", "MAX_NESTING",
           "MAX_SETTING_CHARS", "MEMORY_CAP_BYTES", "MIN_STEPS", "check_consistency",
           "estimate_memory", "hildreth_work", "move_growth", "setting_keys"]


MAX_CONFIG_BYTES = 1 << 20
"""Largest accepted ``--config`` file, bytes (1 MiB; the shipped scenarios are < 1 KiB)."""

MAX_NESTING = 16
"""Deepest accepted nesting of tables/arrays in a config file or a ``--set`` value."""

MAX_SETTING_CHARS = 10_000
"""Longest accepted ``KEY=VALUE`` setting, characters."""

MIN_STEPS = 10
"""Fewest control steps a run may have (``round(duration / controller.dt)``)."""

MEMORY_CAP_BYTES = 2 << 30
"""Largest memory estimate (:func:`estimate_memory`) a configuration may need: 2 GiB."""

HILDRETH_WORK_CAP = 10**10
"""Largest worst case of Hildreth's work a configuration may ask for, in row updates
(:func:`hildreth_work`: ``controller.max_sweeps`` x constraint rows x control steps).

A sweep visits every row; a row whose multiplier moves also updates every slack (one
multiply-add per row). Measured on ``fast-circle`` (274 rows, 300 steps, Hildreth with
``tol = 1e-15``, which never converges; 2-core machine under load, compiled sweeps): 0.9 us
per sweep, about 3 ns per row update, so the cap is about 30 s of sweeps when few
multipliers move, and more when many do. The shipped scenarios with Hildreth ask for at
most 5e8 (``realistic-circle``); ``max_sweeps = 10**7`` on ``fast-circle`` asks for 8.5e11
(about 40 minutes)."""

MAX_MOVE_GROWTH = 1e5
"""Largest growth of the predicted move norms ``||alpha^m L(m)|| / ||L(0)||`` over the
constraint instants accepted with Hildreth's method (:func:`move_growth`).

Exponential weighting scales the constraint rows at instant ``m`` by ``alpha^m``; when they
span many decades Hildreth's coordinate ascent stalls. Measured on ``paper-circle`` (linear
plant, 5 s, Hildreth, tol 1e-8, 10 constraint instants): growth 4.8e4 at alpha = 3.5 gave
0/50 non-converged QPs, 1.6e5 at alpha = 4 gave 2/50, 1.2e6 at alpha = 5 gave 4/50, 6e8 at
alpha = 10 gave 37/50 (each through the exact fallback, ~200x slower). The active-set method
is not affected (0/50 at alpha = 10). The paper's cond(Omega) *falls* with alpha (4e13 at
alpha = 1, 9 at alpha = 10): the Hessian is not the problem, the constraint rows are.
Printed by ``python scripts/measure_refusal_thresholds.py alpha``."""

_N_STATES, _N_INPUTS, _N_OUTPUTS = 12, 4, 4  # hover model: states, inputs [u1..u4], [x y z psi]

_IGNORED_BY_KIND: dict[str, tuple[str, ...]] = {
    "lqr": ("controller.a", "controller.N", "controller.Np", "controller.alpha",
            "controller.constraint_instants", "controller.preview", "controller.solver",
            "controller.max_sweeps", "controller.tol", "controller.on_failure",
            "controller.backend", "limits.tilt_deg", "limits.vz_max", "limits.z_min",
            "limits.z_max", "limits.penalty", "limits.quadratic_penalty", "limits.instants"),
    "clipped": ("controller.constraint_instants", "controller.solver", "controller.max_sweeps",
                "controller.tol", "controller.on_failure", "controller.backend",
                "limits.tilt_deg", "limits.vz_max", "limits.z_min", "limits.z_max",
                "limits.penalty", "limits.quadratic_penalty", "limits.instants"),
}
"""Keys a controller kind does not use: the LQR baseline is the unconstrained infinite-horizon
design clipped to the input bounds, the clipped MPC is the unconstrained Laguerre MPC (no QP,
reference backend) clipped to them."""


def _read_config_file(path: Path) -> str:
    """A bounded, non-blocking read of a regular UTF-8 file of at most MAX_CONFIG_BYTES."""
    where = f"Cannot read config file {str(path)!r}"
    try:
        # O_NONBLOCK: opening a FIFO without a writer must not hang
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{where}: not a regular file (give a .toml file)")
        if st.st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{where}: {st.st_size} bytes; at most {MAX_CONFIG_BYTES} "
                              "bytes (1 MiB) are accepted")
        chunks, total = [], 0
        while total <= MAX_CONFIG_BYTES:
            b = os.read(fd, min(65536, MAX_CONFIG_BYTES + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
    except OSError as exc:
        raise ConfigError(f"{where}: {exc.strerror}") from exc
    finally:
        os.close(fd)
    if total > MAX_CONFIG_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_CONFIG_BYTES} bytes (1 MiB)")
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8"
                          ) from exc


def _check_depth(obj: Any, where: str, depth: int = 0) -> None:
    if depth > MAX_NESTING:
        raise ConfigError(f"{where} is nested too deeply (at most {MAX_NESTING} levels)")
    if isinstance(obj, Mapping):
        for v in obj.values():
            _check_depth(v, where, depth + 1)
    elif isinstance(obj, list):
        for v in obj:
            _check_depth(v, where, depth + 1)


def _flat_keys(d: Mapping[str, Any], where: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        if isinstance(v, Mapping) and f"{where}{k}" != "trajectory":
            out += _flat_keys(v, f"{where}{k}.")
        else:
            out.append(f"{where}{k}")
    return out


def setting_keys(settings: Iterable[str]) -> list[str]:
    """The keys of ``KEY=VALUE`` settings (stripped)."""
    return [s.split("=", 1)[0].strip() for s in settings if isinstance(s, str) and "=" in s]


def _check_finite(v: Any, path: str) -> None:
    """Reject NaN and infinite numbers anywhere in the configuration, naming the key."""
    if isinstance(v, Mapping):
        for k, x in v.items():
            _check_finite(x, f"{path}.{k}" if path else str(k))
    elif isinstance(v, list):
        for i, x in enumerate(v):
            _check_finite(x, f"{path}[{i}]")
    elif isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"Key {path!r} = {v!r} is invalid: expected a finite number")


def _rows(cfg: Mapping[str, Any]) -> tuple[int, int, int]:
    """Upper bounds of (constraint rows, slack variables, soft bounded quantities)."""
    c, lim = cfg["controller"], cfg["limits"]
    if c["kind"] != "laguerre":
        return 0, 0, 0
    n_q = 2 * (lim["tilt_deg"] > 0) + (lim["vz_max"] > 0) + (
        lim["z_min"] != 0 or lim["z_max"] != 0)
    rows = int(c["constraint_instants"]) * 4 * _N_INPUTS + 2 * n_q * int(lim["instants"]) + n_q
    return rows, n_q, n_q


def estimate_memory(cfg: Mapping[str, Any]) -> int:
    """Bytes the prediction, constraint, solver and simulation arrays of a validated
    configuration need (float64), an upper estimate: on two large designs (Np = 500, N = 20,
    300 constraint instants, a = 0.9; Np = 2000, N = 60) it was 1.9x and 1.6x the measured
    increase of peak RSS during :func:`~lagmpc_quadrotor.scenarios.build.build`
    (``python scripts/measure_refusal_thresholds.py memory``).

    Counted: ``W``, ``W_w``, ``Phi`` and the controller's preview copies
    (``6 Np n_eta n_x``), the stacked least-squares matrix and its QR factor
    (``2 (Np r + n_eta) n_eta``), the constraint rows (``n_rows (3 n_z + 2 n_p)``), the
    dense dual data of two solvers (``2 (2 n_rows^2 + 4 n_rows n_z)``), and the simulation
    history (``(K + 1 + Np)(1 + q) + (K + 1)(n + 3 q) + K (3 n_u + 4)``) with
    ``K = round(duration / dt)``.
    """
    c = cfg["controller"]
    n, m, q = _N_STATES, _N_INPUTS, _N_OUTPUTS
    n_x = n + q
    Np = int(c["Np"]) if c["kind"] != "lqr" else 1
    n_eta = m * int(c["N"]) if c["kind"] != "lqr" else 0
    r = q if float(c["alpha"]) == 1.0 else n_x
    rows, n_s, _ = _rows(cfg)
    n_z = n_eta + n_s
    n_p = 1 + m + 2 * n
    K = round(float(cfg["duration"]) / float(c["dt"]))
    floats = (6 * Np * n_eta * n_x + 2 * (Np * r + n_eta) * n_eta + 2 * Np * m * n_eta
              + rows * (3 * n_z + 2 * n_p) + 2 * (2 * rows * rows + 4 * rows * n_z)
              + (K + 1 + Np) * (1 + q) + (K + 1) * (n + 3 * q) + K * (3 * m + 4))
    if rows and (cfg["limits"]["tilt_deg"] > 0 or cfg["limits"]["vz_max"] > 0
                 or cfg["limits"]["z_min"] != 0 or cfg["limits"]["z_max"] != 0):
        floats += Np * n * (n_eta + 2 * n)  # Theta, A^j and their sums
    return 8 * floats


def _gib(b: float) -> str:
    return f"{b / 2**30:.3g} GiB" if b >= 2**27 else f"{b / 2**20:.3g} MiB"


def hildreth_work(cfg: Mapping[str, Any]) -> int:
    """Worst case of Hildreth's row updates over a run (0 unless Hildreth is the solver):
    ``controller.max_sweeps`` x the upper bound of the constraint rows x the control steps
    (see :data:`HILDRETH_WORK_CAP`)."""
    c = cfg["controller"]
    if c["kind"] != "laguerre" or c["solver"] != "hildreth":
        return 0
    K = round(float(cfg["duration"]) / float(c["dt"]))
    return int(c["max_sweeps"]) * _rows(cfg)[0] * K


def move_growth(cfg: Mapping[str, Any]) -> float:
    """``max_m ||alpha^m L(m)|| / ||L(0)||`` over the constraint instants ``m`` (one input):
    how much the exponential weighting enlarges the latest constrained moves."""
    c = cfg["controller"]
    nc = int(c["constraint_instants"])
    G = LaguerreBasis.uniform(1, a=float(c["a"]), N=int(c["N"])).moves(nc)[:, 0, :]
    with np.errstate(over="ignore"):
        norms = np.linalg.norm(G, axis=1) * float(c["alpha"]) ** np.arange(nc)
    return float(norms.max() / norms[0])


def check_consistency(cfg: Mapping[str, Any], *, explicit: frozenset[str] | None = None,
                      ignored: str = "error") -> None:
    """Checks between settings of a schema-valid configuration, with what to change.

    * a run of at least :data:`MIN_STEPS` steps (``controller.dt`` fits ``duration``);
    * ``controller.Np >= controller.N`` (the horizon spans the basis) and the constraint
      instants (``controller.constraint_instants``, ``limits.instants``) within the horizon;
    * with Hildreth and ``alpha > 1``, the growth of the predicted moves at the constraint
      instants below :data:`MAX_MOVE_GROWTH` (exponential weighting ``alpha``);
    * the memory estimate (:func:`estimate_memory`) below :data:`MEMORY_CAP_BYTES`;
    * with Hildreth, the worst case of its work
      (:func:`~lagmpc_quadrotor.scenarios.consistency.hildreth_work`) within
      :data:`~lagmpc_quadrotor.scenarios.consistency.HILDRETH_WORK_CAP`;
    * with ``explicit`` (the keys the user set) and ``ignored="error"``: no key that the
      chosen ``controller.kind`` does not use is set to a value other than its default.

    Raises
    ------
    ConfigError
    """
    if ignored not in ("error", "allow"):
        raise ValueError(f"Parameter ignored must be 'error' or 'allow', got {ignored!r}")
    c, lim = cfg["controller"], cfg["limits"]
    dt, duration = float(c["dt"]), float(cfg["duration"])
    K = round(duration / dt)
    if K < MIN_STEPS:
        raise ConfigError(
            f"Key 'duration' = {duration:g} s with controller.dt = {dt:g} s gives {K} control "
            f"step(s); at least {MIN_STEPS} are needed: raise duration to at least "
            f"{MIN_STEPS * dt:g} s or lower controller.dt")
    kind = c["kind"]
    if explicit is not None and ignored == "error" and kind in _IGNORED_BY_KIND:
        for key in _IGNORED_BY_KIND[kind]:
            if key not in explicit:
                continue
            sec, k = key.split(".")
            if cfg[sec][k] != DEFAULTS[sec][k]:
                raise ConfigError(
                    f"Key {key!r} = {cfg[sec][k]!r} is not used by controller.kind = {kind!r} "
                    f"and would be ignored: remove it or choose controller.kind = 'laguerre'")
    if kind != "lqr":
        Np, N = int(c["Np"]), int(c["N"])
        if Np < N:
            raise ConfigError(
                f"Key 'controller.Np' = {Np} is shorter than controller.N = {N} Laguerre terms "
                f"per input: the horizon must span the basis (Np >= N); raise controller.Np "
                f"or lower controller.N")
        if kind == "laguerre" and int(lim["instants"]) > Np and _rows(cfg)[2]:
            raise ConfigError(
                f"Key 'limits.instants' = {lim['instants']} is invalid: the state limits are "
                f"imposed at instants 1..limits.instants within the horizon, so expected at "
                f"most controller.Np = {Np}")
        if kind == "laguerre" and c["solver"] == "hildreth" and float(c["alpha"]) > 1:
            growth = move_growth(cfg)
            if growth > MAX_MOVE_GROWTH:
                raise ConfigError(
                    f"Key 'controller.alpha' = {c['alpha']:g} makes the predicted moves at the "
                    f"{c['constraint_instants']} constraint instants grow {growth:.2g}-fold "
                    f"(alpha^m; at most {MAX_MOVE_GROWTH:.0e} with Hildreth): most QPs "
                    f"would not converge. Lower controller.alpha or "
                    f"controller.constraint_instants, or use controller.solver = 'active-set'")
    need = estimate_memory(cfg)
    if need > MEMORY_CAP_BYTES:
        raise ConfigError(
            f"This configuration would need about {_gib(need)} of memory (Np = {c['Np']}, "
            f"N = {c['N']}, constraint instants {c['constraint_instants']}, limits.instants "
            f"{lim['instants']}, {K} simulation steps); the cap is {_gib(MEMORY_CAP_BYTES)}: "
            f"lower controller.Np, controller.N, the instants, or duration / controller.dt")
    work = hildreth_work(cfg)
    if work > HILDRETH_WORK_CAP:
        raise ConfigError(
            f"Key 'controller.max_sweeps' = {c['max_sweeps']} lets Hildreth's method make up to "
            f"{work:.2g} row updates over the run ({c['max_sweeps']} sweeps x up to "
            f"{_rows(cfg)[0]} constraint rows x {K} steps); the budget is "
            f"{HILDRETH_WORK_CAP:.0e} (about 30 s): lower controller.max_sweeps (a capped "
            f"solve falls back to controller.on_failure), shorten the run, or use "
            f"controller.solver = 'active-set'")

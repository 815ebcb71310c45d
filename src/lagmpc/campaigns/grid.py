"""Design grids for sweeps: ``KEY=lo:hi:n`` (``n`` evenly spaced values, ends included) or
``KEY=v1,v2,...`` (TOML literals), as a full factorial or a Latin hypercube sample."""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["GridAxis", "GridError", "grid_points", "lhs_points", "parse_grid"]


class GridError(ValueError):
    """A malformed ``--grid`` specification."""


@dataclass(frozen=True)
class GridAxis:
    """One swept key: a range ``(lo, hi, n)`` or explicit ``values``."""

    key: str
    values: tuple[Any, ...]
    lo: float | None = None
    hi: float | None = None


def _lit(raw: str, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raw = raw.strip()
        if not raw:
            raise GridError(f"{where} has an empty value") from None
        return raw


def parse_grid(item: str) -> GridAxis:
    """Parse ``KEY=lo:hi:n`` or ``KEY=v1,v2,...``.

    Raises
    ------
    GridError
        No ``=``, empty key, a range with non-numeric ends, ``lo >= hi`` or ``n < 2``,
        an empty value.
    """
    if "=" not in item:
        raise GridError(f"Grid {item!r} must have the form KEY=lo:hi:n or KEY=v1,v2,...")
    key, spec = (s.strip() for s in item.split("=", 1))
    where = f"Grid {item!r}"
    if not key:
        raise GridError(f"{where} has an empty key")
    if ":" in spec and not spec.startswith(("'", '"')):
        parts = spec.split(":")
        if len(parts) != 3:
            raise GridError(f"{where}: a range is lo:hi:n (3 fields), got {len(parts)}")
        try:
            lo, hi = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError as exc:
            raise GridError(f"{where}: lo and hi must be numbers and n an integer") from exc
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi or n < 2:
            raise GridError(f"{where}: expected finite lo < hi and n >= 2")
        vals = tuple(float(v) for v in np.linspace(lo, hi, n))
        return GridAxis(key, vals, lo, hi)
    vals = tuple(_lit(v, where) for v in spec.split(","))
    if not vals:
        raise GridError(f"{where} has no values")
    return GridAxis(key, vals)


def grid_points(axes: Sequence[GridAxis]) -> list[dict[str, Any]]:
    """Full factorial design: every combination, the last axis varying fastest."""
    if not axes:
        return [{}]
    keys = [a.key for a in axes]
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(a.values for a in axes))]


def lhs_points(axes: Sequence[GridAxis], k: int, seed: int) -> list[dict[str, Any]]:
    """``k`` Latin hypercube points (``scipy.stats.qmc.LatinHypercube``, seeded by ``seed``):
    a range axis is sampled continuously on ``[lo, hi]``, a value list by index."""
    from scipy.stats import qmc

    if k < 1:
        raise GridError(f"Parameter --lhs must be a positive integer, got {k}")
    if not axes:
        return [{}]
    u = qmc.LatinHypercube(d=len(axes), seed=np.random.default_rng(seed)).random(k)
    pts: list[dict[str, Any]] = []
    for row in u:
        pt: dict[str, Any] = {}
        for a, x in zip(axes, row, strict=True):
            if a.lo is not None and a.hi is not None:
                pt[a.key] = float(a.lo + x * (a.hi - a.lo))
            else:
                pt[a.key] = a.values[min(len(a.values) - 1, int(x * len(a.values)))]
        pts.append(pt)
    return pts


def describe(points: Sequence[Mapping[str, Any]]) -> str:
    """``"12 points over controller.a, controller.N"``."""
    keys = list(dict.fromkeys(k for p in points for k in p))
    return f"{len(points)} points over {', '.join(keys) or '(nothing)'}"

"""A campaign: a base configuration, design points, random parameters, seeds and a runner.

Run ``i`` of a campaign with ``M`` replicates per point is replicate ``m = i mod M`` of point
``p = i // M`` (a Monte Carlo campaign has one point and ``M`` = its number of runs).

Seeds
-----
Replicate ``m`` gets the run seed
``int(SeedSequence(seed, spawn_key=(m,)).generate_state(1, uint64)[0] >> 1)``, a 63-bit
integer (``SeedSequence(seed).spawn(...)[m]`` is the same sequence). The same replicate index
gets the same run seed at every design point (common random numbers: designs are compared on
the same disturbances). From the run seed:

- the random parameters are drawn, in the order they were given, with
  ``default_rng(SeedSequence(run_seed, spawn_key=(0,)))``;
- the configuration key ``seed_key`` (``simulation.seed`` for the quadrotor) is set to the run
  seed itself, for the scenario's own random streams (``default_rng(run_seed)`` is independent
  of the draws' child stream), unless that key is itself a campaign parameter.

So any run can be re-run alone from ``(base, parameters, run_seed)``; see
:meth:`CampaignSpec.run_config`.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .distributions import Constant, Distribution, parse_distribution
from .keys import get_key, set_key

__all__ = ["CampaignSpec", "draw_parameters", "run_seed"]


def run_seed(seed: int, replicate: int) -> int:
    """The 63-bit run seed of replicate ``replicate`` of campaign seed ``seed``."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(replicate),))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def _coerce(template: Any, value: Any) -> Any:
    """Round a drawn number to an integer where the base configuration holds an integer."""
    if (isinstance(template, int) and not isinstance(template, bool)
            and isinstance(value, float)):
        return round(value)
    return value


def draw_parameters(base: Mapping[str, Any], params: Sequence[tuple[str, Any]],
                    rseed: int) -> dict[str, Any]:
    """Draw ``params`` (``(key, Distribution | Constant)`` in order) for run seed ``rseed``."""
    rng = np.random.default_rng(np.random.SeedSequence(int(rseed), spawn_key=(0,)))
    return {k: _coerce(get_key(base, k), d.draw(rng)) for k, d in params}


@dataclass(frozen=True)
class CampaignSpec:
    """Everything that determines a campaign's records (execution options excluded).

    Parameters
    ----------
    kind : {'montecarlo', 'sweep'}
    base : dict
        The nominal configuration (plain JSON-ready data).
    runner : str
        ``"module:function"`` of the run function, called as
        ``function(config, base, options) -> dict`` of scalar metrics.
    seed : int
        Campaign seed ``S`` (non-negative).
    replicates : int
        Runs per design point ``M`` (the number of runs of a Monte Carlo campaign).
    distributions : tuple of (str, str)
        ``(key, distribution text)`` in draw order.
    points : tuple of dict
        Design points ``{key: value}`` (one empty point for Monte Carlo).
    seed_key : str or None
        Configuration key that receives the run seed.
    options : dict
        Passed to the runner (e.g. how the controller is designed).
    """

    kind: str
    base: dict[str, Any]
    runner: str
    seed: int = 0
    replicates: int = 1
    distributions: tuple[tuple[str, str], ...] = ()
    points: tuple[dict[str, Any], ...] = ({},)
    seed_key: str | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in ("montecarlo", "sweep"):
            raise ValueError(f"Parameter kind must be 'montecarlo' or 'sweep', got {self.kind!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"Parameter seed must be a non-negative integer, got {self.seed!r}")
        if (isinstance(self.replicates, bool) or not isinstance(self.replicates, int)
                or self.replicates < 1):
            raise ValueError(
                f"Parameter replicates must be a positive integer, got {self.replicates!r}")
        if not self.points:
            raise ValueError("Parameter points must hold at least one design point")
        if ":" not in self.runner:
            raise ValueError(f"Parameter runner must be 'module:function', got {self.runner!r}")
        # every key must exist in the base configuration
        for k, _ in self.distributions:
            get_key(self.base, k)
        for pt in self.points:
            for k in pt:
                get_key(self.base, k)
        if self.seed_key is not None:
            get_key(self.base, self.seed_key)

    # ------------------------------------------------------------------ structure
    @property
    def n_points(self) -> int:
        """Number of design points."""
        return len(self.points)

    @property
    def n_runs(self) -> int:
        """Total number of runs ``n_points * replicates``."""
        return self.n_points * self.replicates

    def parsed_distributions(self) -> list[tuple[str, Distribution | Constant]]:
        """The distributions, parsed."""
        return [(k, parse_distribution(t, key=k)) for k, t in self.distributions]

    def parameter_keys(self) -> list[str]:
        """Keys that vary: design-point keys then distribution keys (each once)."""
        keys = list(dict.fromkeys(k for pt in self.points for k in pt))
        return keys + [k for k, _ in self.distributions if k not in keys]

    def locate(self, run: int) -> tuple[int, int]:
        """``(point, replicate)`` of run index ``run``."""
        if not 0 <= run < self.n_runs:
            raise ValueError(f"Parameter run must be in [0, {self.n_runs}), got {run}")
        return divmod(int(run), self.replicates)

    def run_seed(self, run: int) -> int:
        """The run seed of run ``run``."""
        return run_seed(self.seed, self.locate(run)[1])

    def run_parameters(self, run: int) -> tuple[int, dict[str, Any]]:
        """``(run seed, {key: value})`` of run ``run``: its design point, then its draws."""
        point, _ = self.locate(run)
        rseed = self.run_seed(run)
        values = {k: _coerce(get_key(self.base, k), v) for k, v in self.points[point].items()}
        values.update(draw_parameters(self.base, self.parsed_distributions(), rseed))
        return rseed, values

    def run_config(self, run: int) -> tuple[int, dict[str, Any], dict[str, Any]]:
        """``(run seed, parameters, configuration)`` of run ``run``."""
        rseed, values = self.run_parameters(run)
        return rseed, values, apply_parameters(self.base, values, rseed, self.seed_key)

    # ------------------------------------------------------------------ identity
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (inverse of :meth:`from_dict`)."""
        return {"kind": self.kind, "base": self.base, "runner": self.runner, "seed": self.seed,
                "replicates": self.replicates,
                "distributions": [list(x) for x in self.distributions],
                "points": list(self.points), "seed_key": self.seed_key,
                "options": self.options}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CampaignSpec:
        """Rebuild from :meth:`to_dict`."""
        return cls(kind=d["kind"], base=d["base"], runner=d["runner"], seed=int(d["seed"]),
                   replicates=int(d["replicates"]),
                   distributions=tuple((str(k), str(t)) for k, t in d["distributions"]),
                   points=tuple(dict(p) for p in d["points"]), seed_key=d.get("seed_key"),
                   options=dict(d.get("options", {})))

    def fingerprint(self) -> str:
        """SHA-256 of everything that fixes the records of runs ``0..n_runs-1``.

        A Monte Carlo campaign's number of runs is left out: run ``i``'s record does not
        depend on it, so a campaign can be extended with more runs into the same directory.
        """
        d = self.to_dict()
        if self.kind == "montecarlo":
            d.pop("replicates")
        blob = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=True)
        return hashlib.sha256(blob.encode()).hexdigest()


def apply_parameters(base: Mapping[str, Any], values: Mapping[str, Any], rseed: int,
                     seed_key: str | None) -> dict[str, Any]:
    """A copy of ``base`` with ``values`` set and ``seed_key`` set to ``rseed``."""
    cfg = copy.deepcopy(dict(base))
    if seed_key is not None and seed_key not in values:
        set_key(cfg, seed_key, int(rseed))
    for k, v in values.items():
        set_key(cfg, k, v)
    return cfg

"""Distributions of campaign parameters, parsed from ``KEY=DIST`` strings.

Forms (whitespace ignored, arguments are TOML literals):

- ``uniform(a, b)``: uniform on ``[a, b)``, ``a < b``;
- ``normal(mu, sigma)``: Gaussian, ``sigma >= 0``;
- ``lognormal(mu, sigma)``: ``exp(N(mu, sigma^2))`` (numpy's convention: ``mu`` and ``sigma``
  are those of the underlying normal), ``sigma >= 0``;
- ``choice(v1, v2, ...)``: one of the values with equal probability (any TOML literals);
- anything else: a constant, read as a TOML literal (``0.5``, ``true``, ``[1, 0, 0]``,
  ``"compiled"``) or, failing that, as a bare string (as ``lagmpc simulate --set`` does).

A draw uses the :class:`numpy.random.Generator` it is given; one draw consumes a fixed number
of variates per distribution (1 for every random form, 0 for constants), so a run's draws
depend only on its generator and the ordered list of distributions.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Constant", "Distribution", "DistributionError", "looks_like_distribution",
           "parse_assignment", "parse_distribution", "split_settings"]


class DistributionError(ValueError):
    """A distribution string that cannot be parsed or has invalid parameters."""


_FORMS = "uniform(a,b), normal(mu,sigma), lognormal(mu,sigma), choice(v1,v2,...) or a constant"
_CALL = re.compile(r"^\s*([A-Za-z_]\w*)\s*\((.*)\)\s*$", re.DOTALL)


@dataclass(frozen=True)
class Distribution:
    """A random parameter: ``kind`` in {'uniform', 'normal', 'lognormal', 'choice'}."""

    kind: str
    args: tuple[Any, ...]
    text: str

    def draw(self, rng: np.random.Generator) -> Any:
        """One value drawn with ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        if self.kind == "lognormal":
            return float(rng.lognormal(self.args[0], self.args[1]))
        return self.args[int(rng.integers(len(self.args)))]

    @property
    def random(self) -> bool:
        """Whether the value varies from run to run."""
        return True


@dataclass(frozen=True)
class Constant:
    """A fixed parameter value."""

    value: Any
    text: str

    def draw(self, rng: np.random.Generator) -> Any:
        """The constant (``rng`` unused)."""
        return self.value

    @property
    def random(self) -> bool:
        """Always False."""
        return False


def _literal(raw: str, *, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError as exc:
        raise DistributionError(f"{where}: {raw.strip()!r} is not a TOML literal") from exc


def _split_args(body: str) -> list[str]:
    """Split on top-level commas (lists and strings may contain commas)."""
    out, depth, cur, quote = [], 0, "", ""
    for ch in body:
        if quote:
            cur += ch
            if ch == quote:
                quote = ""
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    if cur.strip() or out:
        out.append(cur)
    return list(out)


def parse_distribution(text: str, *, key: str = "value") -> Distribution | Constant:
    """Parse one distribution string (see the module docstring).

    Raises
    ------
    DistributionError
        Unknown distribution name, wrong number or type of arguments, empty or inverted
        range, negative spread, non-finite number. The message names ``key``.
    """
    if not isinstance(text, str) or not text.strip():
        raise DistributionError(f"Distribution of {key!r} is empty: expected {_FORMS}")
    m = _CALL.match(text)
    if m is None:
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            if any(c in text for c in "()[]{},"):
                raise DistributionError(
                    f"Distribution of {key!r} = {text!r} is malformed: expected {_FORMS}"
                ) from None
            value = text.strip()
        return Constant(value, text.strip())
    name, body = m.group(1), m.group(2)
    where = f"Distribution of {key!r} = {text.strip()!r}"
    raw = _split_args(body)
    if any(not a.strip() for a in raw):
        raise DistributionError(f"{where} has an empty argument")
    args = [_literal(a, where=where) for a in raw]
    if name == "choice":
        if not args:
            raise DistributionError(f"{where} needs at least one value")
        return Distribution("choice", tuple(args), text.strip())
    if name not in ("uniform", "normal", "lognormal"):
        raise DistributionError(f"{where}: unknown distribution {name!r}; expected {_FORMS}")
    if len(args) != 2:
        raise DistributionError(f"{where} takes 2 arguments, got {len(args)}")
    for a in args:
        if isinstance(a, bool) or not isinstance(a, int | float) or not math.isfinite(a):
            raise DistributionError(f"{where}: arguments must be finite numbers, got {a!r}")
    a, b = float(args[0]), float(args[1])
    if name == "uniform" and not a < b:
        raise DistributionError(f"{where}: expected a < b, got a = {a}, b = {b}")
    if name in ("normal", "lognormal") and b < 0:
        raise DistributionError(f"{where}: expected sigma >= 0, got {b}")
    return Distribution(name, (a, b), text.strip())


def parse_assignment(item: str) -> tuple[str, Distribution | Constant]:
    """Parse ``KEY=DIST`` into the key and its distribution.

    Raises
    ------
    DistributionError
        No ``=``, an empty key, or an invalid distribution.
    """
    if not isinstance(item, str) or "=" not in item:
        raise DistributionError(f"Setting {item!r} must have the form KEY=DIST")
    key, text = (s.strip() for s in item.split("=", 1))
    if not key:
        raise DistributionError(f"Setting {item!r} has an empty key")
    return key, parse_distribution(text, key=key)


def looks_like_distribution(text: str) -> bool:
    """Whether ``text`` has the form ``name(...)`` (a distribution call, valid or not)."""
    return isinstance(text, str) and _CALL.match(text) is not None


def split_settings(items: list[str] | tuple[str, ...]
                   ) -> tuple[list[str], list[tuple[str, str]]]:
    """Split ``KEY=VALUE`` / ``KEY=DIST`` strings into constant settings (kept verbatim, for
    the application's own ``KEY=VALUE`` parser) and ``(key, distribution text)`` pairs, each
    distribution parsed once to check it.

    Raises
    ------
    DistributionError
        A ``name(...)`` value that is not a valid distribution, or an item without ``=``.
    """
    consts: list[str] = []
    dists: list[tuple[str, str]] = []
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise DistributionError(f"Setting {item!r} must have the form KEY=VALUE or KEY=DIST")
        key, text = (s.strip() for s in item.split("=", 1))
        if looks_like_distribution(text):
            parse_distribution(text, key=key)
            dists.append((key, text))
        else:
            consts.append(item)
    return consts, dists

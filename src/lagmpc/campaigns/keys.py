"""Dotted configuration keys with optional list indices: ``vehicle.mass``,
``simulation.external_force[0]``.

A key names one scalar leaf of a nested ``dict``/``list`` configuration. Every component of
the key must already exist: campaigns vary keys of a configuration, they do not invent keys.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

__all__ = ["KeyPathError", "get_key", "parse_key", "set_key"]

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)$")


class KeyPathError(ValueError):
    """A campaign key that is malformed or absent from the configuration."""


def parse_key(key: str) -> tuple[str | int, ...]:
    """Split ``"a.b[0]"`` into ``("a", "b", 0)``.

    Raises
    ------
    KeyPathError
        The key is empty or a component is not ``name`` or ``name[i]...``.
    """
    if not isinstance(key, str) or not key.strip():
        raise KeyPathError(f"Parameter key must be a non-empty string like 'vehicle.mass', "
                        f"got {key!r}")
    out: list[str | int] = []
    for part in key.strip().split("."):
        m = _PART.match(part)
        if m is None:
            raise KeyPathError(f"Key {key!r} is malformed at {part!r}: expected name or name[i]")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(out)


def _walk(cfg: Any, path: tuple[str | int, ...], key: str) -> tuple[Any, str | int]:
    node = cfg
    for i, p in enumerate(path[:-1]):
        node = _child(node, p, key, path[:i + 1])
    last = path[-1]
    _child(node, last, key, path)
    return node, last


def _child(node: Any, p: str | int, key: str, upto: tuple[str | int, ...]) -> Any:
    if isinstance(p, int):
        if not isinstance(node, list) or not -len(node) <= p < len(node):
            raise KeyPathError(f"Key {key!r}: index [{p}] is out of range or not on a list")
        return node[p]
    if not isinstance(node, Mapping) or p not in node:
        where = ".".join(str(x) for x in upto)
        raise KeyPathError(f"Key {key!r}: {where!r} is not in the configuration")
    return node[p]


def get_key(cfg: Mapping[str, Any], key: str) -> Any:
    """The value at ``key`` (see :func:`parse_key`)."""
    node, last = _walk(cfg, parse_key(key), key)
    return node[last]


def set_key(cfg: dict[str, Any], key: str, value: Any) -> None:
    """Set the existing leaf ``key`` of ``cfg`` in place (the caller copies ``cfg`` first)."""
    node, last = _walk(cfg, parse_key(key), key)
    if isinstance(node[last], Mapping):
        raise KeyPathError(f"Key {key!r} names a table, not a value")
    node[last] = value

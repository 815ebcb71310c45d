"""Rendering of the step specification (:mod:`lagmpc.control.step_spec`) into C and ctypes.

The generated header's code blocks and its workspace struct, and the ctypes structure the
binding reads the workspace through, are rendered here from the specification's tables, so
the C and the Python sides cannot drift apart. Text is rendered at the level of the
templates (``${P}`` and ``${PU}`` stand for the prefix and its upper case; the generator
substitutes them with everything else).
"""

from __future__ import annotations

import ctypes
import enum
import re
from collections.abc import Iterable, Mapping
from typing import Any

from ..control.step_spec import (
    C_WORKSPACE,
    CMember,
    CReturn,
    FallbackCode,
    PolicyCode,
    StatusCode,
    evaluate,
)

__all__ = ["c_literal", "header_blocks", "workspace_ctypes", "workspace_struct"]

_COMMENT_COLUMN = 42
"""Column of the members' comments in the workspace struct (at the template level)."""


def c_literal(value: float | int) -> str:
    """A C literal of ``value`` that reads back as the same double: the shortest ``repr``,
    in exponent form below 1e-2 (``1e-3``, not ``0.001``)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    s = repr(float(value))
    if "e" in s or not 0.0 < abs(value) < 1e-2:
        return s
    digits = next(d for d in range(17) if float(f"{value:.{d}e}") == float(value))
    mantissa, exponent = f"{value:.{digits}e}".split("e")  # the fewest digits that read back
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


def _defines(codes: type[enum.IntEnum], prefix: str, column: int) -> str:
    """``#define ${PU}_<prefix><NAME> <value>`` per member, its doc as a comment at
    ``column`` (continuation lines under the comment's text)."""
    lines = []
    for code in codes:
        head = f"#define ${{PU}}_{prefix}{code.name} {int(code)}"
        doc = getattr(code, "doc", "")
        if not doc:
            lines.append(head)
            continue
        first, *rest = doc.split("\n")
        pad = " " * max(1, column - len(head))
        lines.append(f"{head}{pad}/* {first}" + ("" if rest else " */"))
        for k, more in enumerate(rest):
            lines.append(" " * (column + 3) + more + (" */" if k == len(rest) - 1 else ""))
    return "\n".join(lines)


def header_blocks() -> dict[str, str]:
    """The header's code blocks: ``policy_codes``, ``return_codes``, ``status_codes`` and
    ``fallback_codes``."""
    return {"policy_codes": _defines(PolicyCode, "POLICY_", 35),
            "return_codes": _defines(CReturn, "", 32),
            "status_codes": _defines(StatusCode, "STATUS_", 0),
            "fallback_codes": _defines(FallbackCode, "FALLBACK_", 37)}


_KIND_C = {"real": "${P}_real", "int": "int", "uchar": "unsigned char"}
_NAME = re.compile(r"[A-Z][A-Z0-9_]*")


def _c_extent(extent: str) -> str:
    """An extent expression with the header's macro names (``DIM_Z * DIM_Z`` ->
    ``${PU}_DIM_Z * ${PU}_DIM_Z``)."""
    return _NAME.sub(lambda m: f"${{PU}}_{m.group(0)}", extent)


def workspace_struct(members: Iterable[CMember] = C_WORKSPACE) -> str:
    """The members of ``${P}_workspace`` (the lines between ``typedef struct {`` and
    ``} ${P}_workspace;``), conditional groups in ``#if ${PU}_<condition>``."""
    lines: list[str] = []
    condition = ""
    for mem in members:
        if mem.condition != condition:
            if condition:
                lines.append("#endif")
            if mem.condition:
                lines.append(f"#if ${{PU}}_{mem.condition}")
            condition = mem.condition
        if mem.section:
            lines.append(f"    /* {mem.section} */")
        decl = f"    {_KIND_C[mem.kind]} {mem.name}"
        decl += f"[{_c_extent(mem.extent)}];" if mem.extent else ";"
        if mem.doc:
            decl += " " * max(1, _COMMENT_COLUMN - len(decl)) + f"/* {mem.doc} */"
        lines.append(decl)
    if condition:
        lines.append("#endif")
    return "\n".join(lines)


def workspace_ctypes(extents: Mapping[str, int], real: type, *,
                     conditions: Mapping[str, bool],
                     members: Iterable[CMember] = C_WORKSPACE) -> type[ctypes.Structure]:
    """A ctypes structure with the layout of the generated workspace.

    Parameters
    ----------
    extents : mapping
        The header's sizes (``N``, ``M``, ``NX``, ``NP``, ``DIM_*``, ``DA_*``).
    real : ctypes type
        ``ctypes.c_double`` or ``ctypes.c_float``.
    conditions : mapping
        The value of each member condition (``{"DASET": True}``).
    members : iterable of CMember
        The struct's members (default the step's workspace).
    """
    kinds: dict[str, Any] = {"real": real, "int": ctypes.c_int, "uchar": ctypes.c_ubyte}
    fields = []
    for mem in members:
        if mem.condition and not conditions[mem.condition]:
            continue
        ctype = kinds[mem.kind]
        fields.append((mem.name, ctype * int(evaluate(mem.extent, extents)) if mem.extent
                       else ctype))
    return type("Workspace", (ctypes.Structure,), {"_fields_": fields})

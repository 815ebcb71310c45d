"""Print lagmpc's import layers and fail on a cycle or an upward import.

Run: python scripts/import_layers.py [--modules]

The top-level ``lagmpc`` package (the user API) and ``__main__`` form the top room, "api".
A module's layer is one more than the highest layer it imports from within lagmpc, so layer 0
imports nothing of ours. The rooms must stack in this order (a room may import only rooms at
or before it): core (laguerre, model, prediction, constraints, _validation, _compile), qp,
control, estimation, sim, codegen, campaigns, quadrotor (the vehicle model), integrations,
app (quadrotor scenarios, paper experiments, CLI), api.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "src" / "lagmpc"
ROOMS = ["core", "qp", "control", "estimation", "sim", "codegen", "campaigns", "quadrotor",
         "integrations", "app", "api"]
APP = ("lagmpc.quadrotor.scenarios", "lagmpc.quadrotor.paper", "lagmpc.quadrotor.cli")
"""The quadrotor *application* (scenarios, paper experiments, CLI) sits above the adapters to
other people's software, which need the quadrotor *model* (params, dynamics, trajectories)."""
API = {"lagmpc", "lagmpc.__main__"}  # the user API and the ``python -m lagmpc`` entry point


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path, name: str) -> set[str]:
    """lagmpc modules imported by ``path`` (module ``name``), at any depth of the file."""
    tree = ast.parse(path.read_text())
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.startswith("lagmpc"):
                subs = {f"{mod}.{alias.name}" for alias in node.names}
                known = subs & KNOWN
                out.update(known if known else {mod})
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("lagmpc"))
    return out


def room(mod: str) -> str:
    if mod in API:
        return "api"
    if mod.startswith(APP):
        return "app"
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in ROOMS else "core"


KNOWN = {module_name(p) for p in ROOT.rglob("*.py")}


def main() -> int:
    files = {module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {m: {d for d in imports(p, m) if d in files and d != m} for m, p in files.items()}
    bad = [(m, d) for m, deps in graph.items() for d in deps
           if ROOMS.index(room(d)) > ROOMS.index(room(m))]
    layer: dict[str, int] = {}

    def depth(m: str, stack: tuple[str, ...] = ()) -> int:
        if m in stack:
            raise SystemExit(f"import cycle: {' -> '.join((*stack, m))}")
        if m not in layer:
            layer[m] = 1 + max((depth(d, (*stack, m)) for d in graph[m]), default=-1)
        return layer[m]

    for m in graph:
        depth(m)
    print("| room | modules | layers |")
    print("|---|---|---|")
    for r in ROOMS:
        mods = sorted(m for m in graph if room(m) == r)
        if mods:
            lo, hi = min(layer[m] for m in mods), max(layer[m] for m in mods)
            print(f"| {r} | {len(mods)} | {lo}–{hi} |")
    if "--modules" in sys.argv:
        for m in sorted(graph, key=lambda m: (layer[m], m)):
            print(f"{layer[m]:2d}  {m}")
    for m, d in bad:
        print(f"upward import: {m} imports {d}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

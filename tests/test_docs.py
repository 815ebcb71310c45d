"""Docstring examples and the README quick start run as written."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import lagmpc

MODULES = [m.name for m in pkgutil.walk_packages(lagmpc.__path__, "lagmpc.")
           if m.name not in ("lagmpc.__main__",)]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_readme_quick_start_runs(capsys):
    text = (Path(__file__).parent.parent / "README.md").read_text()
    block = re.search(r"## Quick start\n\n```python\n(.*?)```", text, re.S).group(1)
    exec(compile(block, "README quick start", "exec"), {})
    out = capsys.readouterr().out
    assert "QPStatus.OPTIMAL" in out


def test_import_layers_have_no_cycle_or_upward_import():
    """scripts/import_layers.py: rooms stack core < qp < control < ... < quadrotor < api."""
    import subprocess
    import sys

    script = Path(__file__).parent.parent / "scripts" / "import_layers.py"
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr

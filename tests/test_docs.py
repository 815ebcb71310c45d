"""Docstring examples and the README quick start run as written."""

import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import lagmpc
import lagmpc_quadrotor

MODULES = [m.name for pkg in (lagmpc, lagmpc_quadrotor)
           for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")
           if m.name != "lagmpc_quadrotor.__main__"]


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


def test_readme_blocks_are_the_published_files():
    """Every generated README table is the text of the results file its study wrote
    (``python scripts/regenerate_results.py --readme-only`` splices them)."""
    from lagmpc_quadrotor.studies import studies

    root = Path(__file__).parent.parent
    text = (root / "README.md").read_text()
    blocks = 0
    for study in studies():
        for block, name in study.readme_blocks.items():
            m = re.search(rf"<!-- {block}:start -->\n(.*?)<!-- {block}:end -->", text, re.S)
            assert m, f"README has no {block} block (study {study.name})"
            body = (root / study.results_dir / name).read_text().rstrip() + "\n"
            assert m.group(1) == body, f"README block {block} differs from {name}"
            blocks += 1
    assert blocks >= 4

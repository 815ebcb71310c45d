"""Examples run headless and print what they claim."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(path, capsys):
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert "completed" in out


def test_quickstart_respects_its_speed_limit(capsys):
    runpy.run_path(str(EXAMPLES[[p.name for p in EXAMPLES].index("quickstart.py")]),
                   run_name="__main__")
    out = capsys.readouterr().out
    peak = float(out.split("peak velocity ")[1].split(" ")[0])
    assert peak <= 0.3 + 1e-6
    assert float(out.split("max bound violation ")[1].split()[0]) <= 1e-9

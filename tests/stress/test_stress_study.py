"""``lagmpc stress``: option errors (exit 2, naming the option), the quick variant end to end
(slow: about 40 s on 2 cores) and re-running one of its trials alone."""

import json

import pytest

from lagmpc_quadrotor.cli import main

pytest.importorskip("rotorpy")


@pytest.mark.parametrize(("args", "match"), [
    (["--controller", "pid"], "--controller 'pid' is unknown"),
    (["--experiment", "storm"], "--experiment 'storm' is unknown"),
    (["--trials", "0"], "--trials must be a positive integer"),
    (["--rerun", "sweeps"], "--rerun must be NAME:RUN"),
    (["--rerun", "sweeps:3"], "no campaign 'sweeps'"),
])
def test_bad_options_are_named(tmp_path, capsys, args, match):
    assert main(["stress", "--out", str(tmp_path / "o"), *args]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_quick_variant_end_to_end(tmp_path, capsys):
    out = tmp_path / "stress"
    assert main(["stress", "--quick", "--out", str(out), "--workers", "2", "-q"]) == 0
    text = capsys.readouterr().out
    for name in ("stress.md", "detail.md", "targets.md", "headline.md", "stress.json",
                 "stress_wind.png", "stress_delay.png", "stress_speed.png",
                 "stress_startup.png"):
        assert (out / name).exists(), name
    data = json.loads((out / "stress.json").read_text())
    assert {t["name"] for t in data["targets"]} == {"success", "frontier", "error", "startup",
                                                     "delay", "speed"}
    assert all(p["errors"] == 0 for p in data["points"])
    assert (out / "targets.md").read_text() in text
    assert "| target | verdict | measured |" in (out / "stress.md").read_text()
    log = (out / "campaign" / "executions.jsonl").read_text().splitlines()
    assert len(log) == 1 and json.loads(log[0])["ran"] == sum(
        1 for p in data["points"] for _ in range(p["trials"]))
    # resumable: a second run schedules nothing and writes the same tables
    assert main(["stress", "--quick", "--out", str(out), "--workers", "2", "-q"]) == 0
    assert (out / "targets.md").read_text() in capsys.readouterr().out
    assert len((out / "campaign" / "executions.jsonl").read_text().splitlines()) == 1
    # one trial re-flown alone from its record
    assert main(["stress", "--quick", "--out", str(out), "--rerun", "sweeps:17", "-q"]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True

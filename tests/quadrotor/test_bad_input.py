"""Every bad input is a named error with the right exit code, no NaN in outputs,
output locations checked before any run, quiet broken pipes and Ctrl-C, progress on a TTY.

Each test here failed when it was written (a traceback, a wrong exit code, bare NaN in JSON,
a hang, or a setting silently ignored).
"""

from __future__ import annotations

import importlib
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lagmpc
import lagmpc.jit
from lagmpc_quadrotor import cli
from lagmpc_quadrotor.cli import main
from lagmpc_quadrotor.scenarios import ConfigError, load_scenario

build_mod = importlib.import_module("lagmpc_quadrotor.scenarios.build")
SRC = str(Path(lagmpc.__file__).resolve().parents[1])  # the package under test, for subprocesses
LIN = "plant='linear'"
MIB = 1 << 20  # the config file size cap (MAX_CONFIG_BYTES), checked below
OTHER_BACKEND = "reference" if lagmpc.jit.HAVE_NUMBA else "compiled"  # not the default


def _strict_json(text: str) -> dict:
    """json.loads that rejects NaN/Infinity as a standard JSON parser does."""
    def bad(tok: str) -> None:
        raise ValueError(f"non-standard JSON constant {tok}")
    return json.loads(text, parse_constant=bad)


def _no_traceback(err: str) -> None:
    assert "Traceback" not in err, err


# ------------------------------------------------------------------ exit 2, one line, named
BAD_SETTINGS = [
    # (scenario, settings, message fragment)
    ("paper-helix", ["controller.N.x=1"], r"'controller.N' is a value, not a table"),
    ("paper-helix", ["controller.dt=1e-9"], r"would need about .* GiB of memory"),
    ("paper-helix", ["duration=0.01"], r"gives 0 control step\(s\); at least 10"),
    ("paper-helix", ["controller.dt=9", "duration=5"], r"gives 1 control step"),
    ("paper-helix", ["vehicle.mass=5"], r"cannot lift the vehicle"),
    ("paper-helix", ["controller.output_weights=[inf,1,1,1]"], r"finite non-negative"),
    ("paper-helix", ["controller.output_weights=[nan,1,1,1]"], r"finite non-negative"),
    ("paper-helix", ["trajectory.radius=inf"], r"'trajectory.radius' = inf .* finite"),
    ("fast-circle", ["limits.instants=5000"], r"at most controller.Np = 100"),
    ("paper-helix", ["controller.Np=3", "controller.N=6", "controller.constraint_instants=3"],
     r"Np >= N"),
    ("paper-helix", ["controller.alpha=10"], r"'controller.alpha' = 10 .* grow"),
    ("paper-helix", ["controller.kind='lqr'", "controller.preview=true"],
     r"'controller.preview' = True is not used by controller.kind = 'lqr'"),
    ("paper-helix", ["controller.kind='clipped'", f"controller.backend='{OTHER_BACKEND}'"],
     rf"'controller.backend' = '{OTHER_BACKEND}' is not used by controller.kind = 'clipped'"),
    ("paper-helix", ["controller.kind='lqr'", "limits.tilt_deg=10"],
     r"'limits.tilt_deg' = 10 is not used"),
    ("paper-helix", ["controller.Np=5000", "controller.N=100",
                     "controller.constraint_instants=1000"], r"cap is 2 GiB"),
    ("paper-helix", ["=1"], r"empty key part"),
    ("paper-helix", ["controller..N=1"], r"empty key part"),
    ("paper-helix", ["controller.N=" + "[" * 3000 + "]" * 3000], r"nested too deeply"),
]


@pytest.mark.parametrize(("scenario", "settings", "match"), BAD_SETTINGS)
def test_bad_setting_is_exit_2_with_one_line(scenario, settings, match, capsys):
    argv = ["simulate", scenario, "--set", LIN]
    for s in settings:
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    _no_traceback(err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("lagmpc: error: "), err
    import re

    assert re.search(match, lines[0]), lines[0]


def test_alpha_10_is_accepted_with_the_active_set_solver():
    from lagmpc_quadrotor.scenarios.config import MAX_CONFIG_BYTES, MAX_MOVE_GROWTH, move_growth

    assert MAX_CONFIG_BYTES == MIB
    cfg = load_scenario("paper-circle", settings=["controller.alpha=10",
                                                  "controller.solver='active-set'"])
    assert move_growth(cfg) > MAX_MOVE_GROWTH  # refused only for Hildreth


def test_ignored_settings_are_allowed_for_the_report():
    # report applies one set of settings to every controller kind
    load_scenario("fast-circle", settings=["controller.kind='lqr'", "controller.N=8"],
                  ignored="allow")
    with pytest.raises(ConfigError, match=r"'controller\.N' = 8 is not used"):
        load_scenario("fast-circle", settings=["controller.kind='lqr'", "controller.N=8"])


def test_memory_estimate_bounds_a_real_build():
    """The estimate is an upper bound of the arrays built (measured by their nbytes)."""
    from lagmpc_quadrotor.scenarios.config import MEMORY_CAP_BYTES, estimate_memory

    cfg = load_scenario("fast-circle", settings=["controller.Np=300", "controller.N=12",
                                                 "controller.constraint_instants=40",
                                                 "controller.backend='reference'"])
    mpc, *_ = build_mod.build(cfg)
    p = mpc.prediction
    built = sum(a.nbytes for a in (p.W, p.W_w, p.Phi, p.moves, mpc.constraints.M,
                                   mpc.constraints.T))
    n_rows = mpc.constraints.n_rows
    built += 8 * n_rows * n_rows  # the dual Hessian of one solver
    assert built <= estimate_memory(cfg) <= MEMORY_CAP_BYTES


# ------------------------------------------------------------------ config files
@pytest.mark.parametrize(("content", "match"), [
    (b"\xff\xfe\x00garbage\x80", "not UTF-8 text"),
    (("a = " + "[" * 3000 + "]" * 3000 + "\n").encode(), "nested too deeply"),
    (b"[controller]\nN = { x = 1 }\n", "'controller.N' is a value, not a table"),
    (b"[controller]\noutput_weights = [inf, 1, 1, 1]\n", "finite"),
    (b"duration = nan\n", "'duration' = nan is invalid"),
    (b"x" * (MIB + 1), "at most 1048576 bytes"),
], ids=["binary", "deep", "scalar-as-table", "inf", "nan", "too-large"])
def test_bad_config_file(tmp_path, content, match, capsys):
    f = tmp_path / "c.toml"
    f.write_bytes(content)
    assert main(["simulate", "paper-helix", "--config", str(f)]) == 2
    err = capsys.readouterr().err
    _no_traceback(err)
    assert match in err, err


def test_config_directory_is_refused(tmp_path, capsys):
    assert main(["simulate", "paper-helix", "--config", str(tmp_path)]) == 2
    assert "not a regular file" in capsys.readouterr().err


def _lagmpc(*args: str, timeout: float = 60, shell: str | None = None
            ) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC}
    if shell is not None:
        return subprocess.run(shell, shell=True, capture_output=True, text=True, env=env,
                              timeout=timeout, executable="/bin/bash")
    return subprocess.run([sys.executable, "-m", "lagmpc_quadrotor", *args], capture_output=True,
                          text=True, env=env, timeout=timeout)


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_config_special_file_does_not_hang(special, tmp_path):
    path = special
    if special == "fifo":
        if not hasattr(os, "mkfifo"):
            pytest.skip("no FIFOs here")
        path = str(tmp_path / "pipe.toml")
        os.mkfifo(path)
    try:
        p = _lagmpc("simulate", "paper-helix", "--config", path, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f"--config {special} hung")
    assert p.returncode == 2 and "not a regular file" in p.stderr, p.stderr


# ------------------------------------------------------------------ no NaN in outputs
def test_json_has_null_not_nan_and_a_warning(capsys):
    code = main(["simulate", "paper-helix", "--set", "duration=10", "--set", LIN, "--json"])
    assert code == 0
    out, err = capsys.readouterr()
    data = _strict_json(out)
    assert data["metrics"]["rmse_steady"] is None
    assert data["metrics"]["max_error_steady"] is None
    assert "duration 10 s <= transient 20 s: steady-state metrics not computed" in err


def test_text_output_has_dash_not_nan(capsys):
    assert main(["simulate", "paper-helix", "--set", "duration=10", "--set", LIN]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "rmse_steady  [x, y, z] m: –" in out


def test_non_finite_run_prints_dash_and_says_where_it_stopped(capsys):
    """A run stopped by a non-finite state prints "–" for every tracking metric (it printed
    nan) and one warning saying where, not "duration 0.1 s <= transient 20 s" (the
    configured duration was 5 s)."""
    argv = ["simulate", "paper-helix", "--set", "duration=5", "--set", "vehicle.I_xx=1e-9"]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert "non-finite state at t = 0.1 s" in out and "nan" not in out.lower()
    for name in ("rmse", "mae", "mean_error", "max_error", "rmse_steady"):
        assert f"{name:<12} [x, y, z] m: –" in out
    assert "non-finite output at t = 0.1 s: tracking metrics not computed" in err
    assert "duration 0.1 s" not in err
    assert main([*argv, "--json"]) == 1
    metrics = _strict_json(capsys.readouterr().out)["metrics"]
    assert all(metrics[k] is None for k in ("rmse", "mae", "mean_error", "max_error"))


def test_reproduce_short_duration_writes_dash_not_nan(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--out", str(out), "-q", "--no-figures",
                 "--set", "duration=10"]) == 0
    table = (out / "table3.md").read_text()
    assert "nan" not in table.lower() and "– / –" in table
    _strict_json((out / "metrics.json").read_text())
    assert "steady-state metrics not computed" in capsys.readouterr().err


def test_metrics_none_and_strict_json():
    from lagmpc_quadrotor.scenarios import run

    r = run(load_scenario("paper-helix", settings=["duration=5", LIN]))
    m = r.metrics
    assert m.rmse_steady is None and m.max_error_steady is None
    assert any("steady-state metrics not computed" in n for n in m.notes)
    d = m.to_dict()
    json.dumps(d, allow_nan=False)
    # without bounds, margins are inf in the dataclass and null in the dictionary
    from lagmpc.sim.metrics import compute_metrics

    m2 = compute_metrics(r.result, None, transient=0.0)
    assert math.isinf(m2.u_margin_low[0]) and m2.to_dict()["u_margin_low"][0] is None
    assert m2.rmse_steady is not None and m2.notes == ()


# ------------------------------------------------------------------ reproduce refuses plant
@pytest.mark.parametrize("setting", ["plant=linear", "plant='nonlinear'", " plant = 'linear'"])
def test_reproduce_refuses_plant(setting, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--out", str(out), "-q", "--no-figures", "--set", setting]) == 2
    err = capsys.readouterr().err
    assert "reproduce runs both the linear and the nonlinear plant" in err
    assert not out.exists()  # created for the check, removed again: nothing left behind


# ------------------------------------------------------------------ output locations first
def _forbid_runs(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("a simulation ran before the output location was checked")
    monkeypatch.setattr(build_mod, "simulate", boom)


@pytest.mark.parametrize("cmd", ["reproduce", "report", "simulate"])
def test_output_location_is_an_existing_file(cmd, tmp_path, monkeypatch, capsys):
    _forbid_runs(monkeypatch)
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    if cmd == "simulate":
        argv = ["simulate", "paper-helix", "--plots", str(f)]
    else:
        argv = [cmd, "--out", str(f), "-q"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is an existing file; give a directory" in err, err
    assert f.read_text() == "keep me"


@pytest.mark.parametrize("cmd", ["reproduce", "simulate"])
def test_output_location_cannot_be_created(cmd, tmp_path, monkeypatch, capsys):
    _forbid_runs(monkeypatch)
    f = tmp_path / "file.txt"
    f.write_text("")
    target = str(f / "sub")
    argv = (["simulate", "paper-helix", "--plots", target] if cmd == "simulate"
            else [cmd, "--out", target, "-q", "--no-figures"])
    assert main(argv) == 2
    err = capsys.readouterr().err
    _no_traceback(err)
    assert "cannot be created" in err, err


def test_failed_build_leaves_no_output_directory(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    assert main(["reproduce", "--out", str(out), "-q", "--no-figures",
                 "--set", "vehicle.mass=5"]) == 2
    assert "cannot lift the vehicle" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()


# ------------------------------------------------------------------ on_failure = raise
def test_on_failure_raise_in_cli_is_a_message_and_exit_1(capsys):
    code = main(["simulate", "fast-circle", "--set", "duration=3",
                 "--set", "controller.solver='hildreth'", "--set", "controller.max_sweeps=1",
                 "--set", "controller.on_failure='raise'"])
    assert code == 1
    err = capsys.readouterr().err
    _no_traceback(err)
    assert "on_failure = 'raise'" in err and "iteration_limit" in err


# ------------------------------------------------------------------ Ctrl-C and pipes
@pytest.mark.parametrize("cmd", [["simulate", "paper-helix"], ["reproduce", "-q"]])
def test_ctrl_c_is_130_without_traceback(cmd, monkeypatch, tmp_path, capsys):
    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(build_mod, "simulate", interrupted)
    argv = [*cmd, "--out", str(tmp_path / "o"), "--no-figures"] if cmd[0] == "reproduce" \
        else cmd
    try:
        code = main(argv)
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped main() (a traceback for the user)")
    assert code == 130
    err = capsys.readouterr().err
    _no_traceback(err)
    assert "interrupted" in err
    assert not (tmp_path / "o").exists()


def test_closed_pipe_on_scenarios_is_quiet():
    p = _lagmpc(shell=f"{sys.executable} -m lagmpc_quadrotor scenarios | head -1; "
                      "exit ${PIPESTATUS[0]}")
    assert p.returncode == 0, p.stderr
    assert p.stderr == "" and len(p.stdout.splitlines()) == 1


def test_closed_pipe_on_simulate_json_is_quiet():
    p = _lagmpc(shell=f"{sys.executable} -m lagmpc_quadrotor simulate paper-helix --set duration=2 "
                      f"--set \"{LIN}\" --json | head -c 10; exit ${{PIPESTATUS[0]}}")
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr
    assert p.stdout == '{"scenario'


# ------------------------------------------------------------------ progress
class _FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_tty_only_and_json_stays_clean(monkeypatch, capsys):
    pytest.importorskip("tqdm")
    fake = _FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake)
    assert main(["simulate", "paper-helix", "--set", "duration=12", "--set", LIN,
                 "--set", "metrics.transient=5", "--json"]) == 0
    out = capsys.readouterr().out
    _strict_json(out)  # stdout is one JSON object, nothing else
    bar = fake.getvalue()
    assert "/120 [" in bar and "step/s" in bar and "paper-helix" in bar
    fake2 = _FakeTTY()
    monkeypatch.setattr(sys, "stderr", fake2)
    assert main(["simulate", "paper-helix", "--set", "duration=12", "--set", LIN, "-q",
                 "--set", "metrics.transient=5", "--json"]) == 0
    assert fake2.getvalue() == ""
    capsys.readouterr()


def test_no_progress_bar_when_stderr_is_not_a_tty(capsys):
    assert main(["simulate", "paper-helix", "--set", "duration=12", "--set", LIN,
                 "--set", "metrics.transient=5"]) == 0
    assert "step/s" not in capsys.readouterr().err


def test_simulate_calls_progress_about_every_percent():
    from lagmpc_quadrotor.scenarios import run

    calls: list[tuple[int, int]] = []
    run(load_scenario("paper-helix", settings=["duration=25", LIN]),
        progress=lambda k, K: calls.append((k, K)))
    assert calls[-1] == (250, 250)
    ks = np.array([k for k, _ in calls])
    assert len(calls) >= 100 and np.diff(ks).max() <= 3


def test_progress_helper_without_tqdm(monkeypatch):
    monkeypatch.setattr(sys, "stderr", _FakeTTY())
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import fails
    prog = cli._Progress(quiet=False)
    assert not prog.bar_enabled
    prog.steps(1, 10)  # no error, nothing shown
    prog.close()


# ------------------------------------------------------------------ CLI fuzz over --set
def _fuzz_strategies():
    from hypothesis import strategies as st

    from lagmpc_quadrotor.scenarios import SCHEMA

    keys = sorted(SCHEMA)
    odd = ["0", "-1", "1e-9", "0.5", "1", "2", "3", "7", "100", "1e9", "inf", "-inf", "nan",
           "1e400", "'x'", "''", "true", "false", "[1, 2]", "[inf, 1, 1, 1]", "[1, 1, 1, 1]",
           "[0, 0, 0, 0]", "[0.0, 0.0, 1.0]", "{a = 1}", "", "[[[[1]]]]", "0x10", "5000",
           "'hildreth'", "'active-set'", "'lqr'", "'clipped'", "'compiled'", "'raise'",
           "'linear'", "1979-05-27", "\"\\u0000\"", "-0.0", "1_000", "12.5"]
    value = st.one_of(st.sampled_from(odd), st.integers(-10, 10**4).map(str),
                      st.floats(allow_nan=True, allow_infinity=True).map(repr),
                      st.text(max_size=8))
    key = st.one_of(st.sampled_from(keys), st.sampled_from(keys).map(lambda k: k + ".x"),
                    st.sampled_from(["controller", "limits", "vehicle", "trajectory.kind",
                                     "trajectory.radius", "name", "x", "controller.N.x.y"]))
    return st.lists(st.tuples(key, value), min_size=1, max_size=2)


try:
    from hypothesis import HealthCheck, given, settings

    @pytest.mark.slow
    @settings(derandomize=True, database=None, deadline=None, max_examples=200,
              suppress_health_check=[HealthCheck.too_slow,
                                     HealthCheck.function_scoped_fixture])
    @given(items=_fuzz_strategies())
    def test_cli_fuzz_exit_codes_and_no_traceback(items, capsys):
        argv = ["simulate", "paper-helix", "--set", LIN]
        keys = [k for k, _ in items]
        for k, v in items:
            argv += ["--set", f"{k}={v}"]
        if "duration" not in keys:
            argv += ["--set", "duration=2"]
        if "metrics.transient" not in keys:
            argv += ["--set", "metrics.transient=1"]
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse usage errors exit 2
            code = exc.code
        out, err = capsys.readouterr()
        log = os.environ.get("LAGMPC_FUZZ_LOG")  # optional tally of the fuzzing
        if log:
            with open(log, "a") as fh:
                fh.write(json.dumps({"argv": argv[4:], "code": code,
                                     "traceback": "Traceback" in err,
                                     "nan": "nan" in out.lower()}) + "\n")
        assert code in (0, 1, 2), (argv, code, err)
        _no_traceback(err)
        if code == 2:
            assert err.startswith("lagmpc: error: ") or "usage:" in err, err
        if code == 0:
            assert "nan" not in out.lower().replace("nanosecond", ""), out
except ImportError:  # pragma: no cover - hypothesis is in the test extra
    pass

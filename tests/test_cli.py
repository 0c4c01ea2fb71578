"""The run CLI: bad input is rejected before any simulation, JSON output has the documented keys."""

import json
import subprocess
import sys

import pytest

from mjgait.cli import run as run
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS


@pytest.mark.parametrize("argv", [
    ["--crouch", "-5"], ["--crouch", "60"], ["--pushoff", "0"], ["--pushoff", "-3"], ["--crouch", "nan"],
    ["--pushoff", "inf"], ["--crouch", "abc"], ["--hip-k", "-1"], ["--engine", "bullet"],
    ["--json", "/nonexistent-dir/out.json"], ["--bogus"],
])
def test_bad_input_one_line_exit_2(argv, capsys, monkeypatch):
    # any simulation would be a bug: make the solver explode if it is reached
    import mjgait.gait.continuation

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", lambda *a, **k: pytest.fail("simulated on bad input"))
    rc = run.main(["--engine", "analytic", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "error" in err


def test_unwritable_json_path(tmp_path, capsys):
    # the parent "directory" is a regular file: nothing can be written below it, even as root
    f = tmp_path / "plain-file"
    f.write_text("x")
    assert run.main(["--engine", "analytic", "--json", str(f / "x.json")]) == 2
    assert run.main(["--engine", "analytic", "--json", str(tmp_path)]) == 2  # a directory, not a file
    assert len(capsys.readouterr().err.strip().splitlines()) == 2


def test_json_stdout_is_one_object():
    out = subprocess.run([sys.executable, "-m", "mjgait.cli.run", "--engine", "analytic", "--json", "-"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)  # exactly one JSON document on stdout
    for k in (*MEASURE_KEYS, "energy_J", "floquet_abs", "engine", "params", "periodic", "stable", "status",
              "fixed_point", "solve_time_s"):
        assert k in obj
    assert set(obj["energy_J"]) == set(ENERGY_KEYS)
    assert obj["engine"] == "analytic" and obj["periodic"] and obj["status"] == "ok"
    assert "speed" in out.stderr  # the table went to stderr


def test_no_gait_exit_1(tmp_path):
    # far past the crouch limit (~28 deg) the continuation from the nominal gait fails
    path = tmp_path / "r.json"
    rc = run.main(["--engine", "analytic", "--crouch", "45", "--json", str(path)])
    obj = json.loads(path.read_text())
    assert rc == 1
    assert obj["periodic"] is False and obj["status"] != "ok"


def test_period_through_the_mjgait_command():
    # --period is 1 or 2: anything else is one line and exit 2 before any simulation, from `mjgait run` too
    out = subprocess.run([sys.executable, "-m", "mjgait", "run", "--period", "3"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip().splitlines() == [
        "python -m mjgait run: error: argument --period: invalid choice: 3 (choose from 1, 2)"]


def test_period_1_is_the_default(monkeypatch):
    # --period 1 is today's run: the same find_gait call and exit code as without it
    import mjgait.gait.continuation
    from mjgait.gait.periodic import PeriodicGait
    from mjgait.walker.params import WalkerParams

    calls = []

    def fake(params, engine):
        calls.append((params, engine))
        return PeriodicGait(WalkerParams(), engine, "not_converged", False, False, None, 1.0, 3, reason="synthetic",
                            solve_time_s=0.1)

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", fake)
    assert run.main(["--engine", "analytic", "--period", "1"]) == 1
    assert run.main(["--engine", "analytic"]) == 1
    assert calls[0] == calls[1] == (WalkerParams(), "analytic")

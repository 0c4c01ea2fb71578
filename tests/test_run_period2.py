"""``mjgait run --period 2``: the two-step gait (a limp) past the push-off period doubling, its JSON and exits."""

import json
import subprocess
import sys

import pytest

from mjgait.cli import run


@pytest.fixture(scope="module")
def limp():
    out = subprocess.run([sys.executable, "-m", "mjgait.run", "--pushoff", "105", "--period", "2", "--engine",
                          "analytic", "--json", "-"], capture_output=True, text=True, timeout=300)
    assert "step 1" in out.stderr and "asymmetry" in out.stderr, out.stderr  # the table went to stderr
    return out.returncode, json.loads(out.stdout)  # exactly one JSON document on stdout


def test_two_step_gait_past_the_period_doubling(limp):
    rc, obj = limp
    assert rc == 0
    assert obj["period"] == 2 and obj["found"] and obj["stable"]
    assert obj["engine"] == "analytic" and obj["param"] == "pushoff_Ns" and obj["params"]["pushoff_Ns"] == 105.0
    # the flip: located to 1e-8 N s at 103.39826 N s (docs/edges.md); 1e-3 allows for changes in the
    # integrator's rounding, while any other edge (or the second flip at 109.81) fails
    assert obj["flip"]["kind"] == "period_doubling" and abs(obj["flip"]["value"] - 103.39826) < 1e-3
    keys = {"step_length_m", "step_time_s", "delta_kfs_deg", "speed_m_s", "foot_clearance_mm"}
    assert len(obj["steps"]) == 2 and all(keys <= set(s) for s in obj["steps"])
    # 1.6 N s past the flip the steps differ by 13 mm (measured 13.15 mm); a symmetric gait would give 0
    a, b = (s["step_length_m"] for s in obj["steps"])
    assert abs(a - b) > 1e-3
    assert obj["step_length_m_diff"] == pytest.approx(abs(a - b), abs=1e-12)
    assert obj["delta_kfs_deg_diff"] is not None and obj["reason"] == ""


def test_no_period_doubling_on_the_way_exit_1(tmp_path, capsys):
    path = tmp_path / "r.json"
    rc = run.main(["--pushoff", "60", "--period", "2", "--engine", "analytic", "--json", str(path)], prog="mjgait run")
    err = capsys.readouterr().err
    assert rc == 1
    (line,) = [ln for ln in err.splitlines() if ln.startswith("mjgait run:")]
    assert "no period doubling between pushoff_Ns = 40 and 60" in line
    obj = json.loads(path.read_text())
    assert obj["found"] is False and obj["steps"] == [] and "no period doubling" in obj["reason"]


@pytest.mark.parametrize("argv, words", [
    (["--period", "3"], "--period"),
    (["--period", "0"], "--period"),
    (["--period", "2"], "--period-param"),                                   # nothing differs from the nominal
    (["--period", "2", "--crouch", "5", "--pushoff", "50"], "--period-param"),  # two differ
    (["--period-param", "pushoff_Ns", "--pushoff", "105"], "--period 2"),    # only with --period 2
    (["--period", "2", "--pushoff", "105", "--compare"], "--compare"),
    (["--period", "2", "--pushoff", "105", "--period-param", "bogus"], "--period-param"),
])
def test_bad_period_input_one_line_exit_2(argv, words, capsys, monkeypatch):
    import mjgait.gait.continuation
    import mjgait.gait.limp

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", lambda *a, **k: pytest.fail("simulated"))
    monkeypatch.setattr(mjgait.gait.limp, "solve_period_two", lambda *a, **k: pytest.fail("simulated"))
    engine = [] if "--compare" in argv else ["--engine", "analytic"]
    assert run.main([*engine, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and words in err[0]


def test_rendering_options_refused_with_period_2(capsys, monkeypatch):
    pytest.importorskip("mjgait.cli.render_options")
    import mjgait.gait.limp

    monkeypatch.setattr(mjgait.gait.limp, "solve_period_two", lambda *a, **k: pytest.fail("simulated"))
    for extra in (["--stick", "a.png"], ["--ghost"], ["--steps", "6"]):
        assert run.main(["--engine", "analytic", "--pushoff", "105", "--period", "2", *extra]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.endswith(f"{extra[0]}: not supported with --period 2")


def test_the_varied_parameter(monkeypatch):
    import argparse

    from mjgait.walker.params import WalkerParams

    ns = argparse.Namespace(period_param=None)
    assert run.period_param(ns, WalkerParams(hip_k_Nm_per_rad=3.0)) == "hip_k_Nm_per_rad"
    assert run.period_param(ns, WalkerParams(crouch_deg=20.0)) == "crouch_deg"
    ns.period_param = "pushoff_Ns"  # named: the others may differ too
    assert run.period_param(ns, WalkerParams(crouch_deg=20.0, pushoff_Ns=105.0)) == "pushoff_Ns"

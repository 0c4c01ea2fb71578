"""Study files: the shipped ones parse and meet the resolution; bad ones give one line and exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from mjgait.cli.sweep import main
from mjgait.studies.machinery.files import SWEEPS_DIR, StudyError, load_study

GOOD = """
[study]
name = "t"
kind = "sweep"
[base]
pushoff_Ns = 40.0
[axis]
param = "crouch_deg"
start = 0.0
min = 0.0
max = 10.0
step = 1.0
"""

# the resolution asked for in the studies issue: finest step per varied parameter
MAX_STEP = {"crouch_deg": 1.0, "pushoff_Ns": 4.0, "hip_k_Nm_per_rad": 0.25, "slope_deg": 0.25}
EXPECTED = {"crouch", "pushoff", "pushoff_x_crouch", "hip", "hip_x_crouch", "crouch_constant_speed",
            "crouch_constant_pushoff_direction", "swing_no_gravity", "swing_fixed_hip"}


# the treatment what-ifs (joint torques issue): coarse on purpose, so that the paper still runs in
# minutes; their finest step per varied parameter, with the studies named here
WHATIF = {"knee_torque_needed", "knee_torque_needed_clearance", "knee_velocity_toe_off", "rectus_femoris",
          "crouch_constant_speed_pushoff_only", "crouch_constant_speed_stiffness_only", "child_crouch",
          "knee_torque_needed_unilateral", "knee_torque_needed_clearance_unilateral"}
WHATIF_MAX_STEP = {"crouch_deg": 22.5, "knee_omega0_rad_s": 1.0, "knee_pulse_Nm": 1.0}


def test_every_shipped_study_parses_at_paper_resolution() -> None:
    studies = {p.stem: load_study(p) for p in SWEEPS_DIR.glob("*.toml")}
    assert EXPECTED <= set(studies)
    assert WHATIF <= set(studies)
    for name, st in studies.items():
        assert st.name == name
        steps = WHATIF_MAX_STEP if name in WHATIF else MAX_STEP
        for ax in (st.axis, st.rows):
            if ax is not None:
                assert ax.step <= steps[ax.param], (name, ax.param, ax.step)


def _run_bad(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str]) -> str:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    rc = main([str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert not (tmp_path / "o").exists()  # nothing ran
    return lines[0]


def test_unknown_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _run_bad(tmp_path, GOOD.replace("step = 1.0", "step = 1.0\nstpe = 2.0"), capsys)
    assert "unknown key 'stpe'" in line and "[axis]" in line


def test_empty_range(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _run_bad(tmp_path, GOOD.replace("max = 10.0", "max = -5.0"), capsys)
    assert "empty range" in line


def test_negative_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _run_bad(tmp_path, GOOD.replace("step = 1.0", "step = -1.0"), capsys)
    assert "'step' must be > 0" in line


def test_zero_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _run_bad(tmp_path, GOOD.replace("step = 1.0", "step = 0.0"), capsys)
    assert "'step' must be > 0" in line


def test_continuation_in_a_field_that_is_not_a_number(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # straight_leg is a switch: a continuation (or a held target) cannot vary it
    text = GOOD.replace('param = "crouch_deg"', 'param = "straight_leg"')
    assert "'straight_leg' is not a number" in _run_bad(tmp_path, text, capsys)


def test_unknown_parameter_and_bad_value(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "unknown walker parameter 'crouch'" in _run_bad(
        tmp_path, GOOD.replace('param = "crouch_deg"', 'param = "crouch"'), capsys)
    assert "pushoff_Ns" in _run_bad(tmp_path, GOOD.replace("pushoff_Ns = 40.0", "pushoff_Ns = -3.0"), capsys)


def test_not_toml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "not valid TOML" in _run_bad(tmp_path, "[study\nname=", capsys)


def test_missing_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main([str(tmp_path / "nope.toml"), "--no-progress"])
    assert rc == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1


def test_values_hit_both_ends_without_float_noise() -> None:
    f = SWEEPS_DIR / "hip.toml"
    ax = load_study(f).axis
    vals = ax.values()
    assert vals[0] == 0.0 and vals[1] == 0.25 and vals[-1] == ax.max
    with pytest.raises(StudyError):
        from mjgait.studies.machinery.files import parse_study

        parse_study({"study": {"name": "x", "kind": "grid"}, "axis": {"param": "crouch_deg", "min": 0,
                                                                     "max": 1, "step": 1}})

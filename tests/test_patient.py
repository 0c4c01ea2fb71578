"""mjgait patient: the fit's round trip, the knee curve files, each lever's dose against a direct solve,
the default (upright) target, the command line's exit codes and outputs.

Analytic engine throughout. Tolerances:

* fit: push-off and hip stiffness within 1e-3 relative of the walker that made the patient (the fit
  holds speed and step length to FIT_TOL = 1e-6 relative, which pins the parameters to about 1e-5);
* knee curves: RMS below 1e-3 deg between a file written from the true gait and the fitted model's
  curve (the files carry 8 digits, the fitted parameters' error moves the curve by about 1e-5 deg);
* doses: a fresh find_gait (from the nominal gait, not the search's warm start) at the dose gives the
  target within 1e-3 deg (the search stops within LEVER_TOL = 1e-4; the rest is the two solves'
  fixed points differing by their Newton tolerance).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mjgait.gait.continuation import find_gait
from mjgait.patient import (
    KNEE_STOP_RULES,
    LEVERS,
    Patient,
    PatientError,
    PatientResult,
    Target,
    compare,
    fit,
    interventions,
    model_knee_curve,
    read_knee_curve,
    write_report,
)
from mjgait.patient.knee_curve import KneeCurveError
from mjgait.walker.params import WalkerParams

#: the synthetic child: 1.30 m, 28 kg, crouch 20 deg, with a push-off and hip spring of its own
CHILD = WalkerParams().scaled(height_m=1.30, mass_kg=28.0).replace(crouch_deg=20.0, pushoff_Ns=10.0,
                                                                   hip_k_Nm_per_rad=0.6)
#: the nominal-size walker in a 15 deg crouch with a hip spring
ADULT = WalkerParams(crouch_deg=15.0, pushoff_Ns=38.0, hip_k_Nm_per_rad=1.0)


def _lever(name: str):
    return next(lv for lv in LEVERS if lv.name == name)


@pytest.fixture(scope="module")
def child_true():
    g = find_gait(CHILD)
    assert g.stable, g.reason
    return g


@pytest.fixture(scope="module")
def child_fit(child_true):
    m = child_true.measures
    return fit(Patient(20.0, m["speed_m_s"], m["step_length_m"], 1.30, 28.0))


@pytest.fixture(scope="module")
def adult_fit():
    m = find_gait(ADULT).measures
    return fit(Patient(15.0, m["speed_m_s"], m["step_length_m"]))


def test_fit_recovers_pushoff_and_stiffness(child_fit):
    f = child_fit
    assert f.reached, f.reason
    assert f.pushoff_Ns == pytest.approx(CHILD.pushoff_Ns, rel=1e-3)
    assert f.hip_k_Nm_per_rad == pytest.approx(CHILD.hip_k_Nm_per_rad, rel=1e-3)
    assert f.residual["max_relative"] < 1e-5
    assert f.params.leg_length_m == pytest.approx(CHILD.leg_length_m) and f.params.crouch_deg == 20.0
    row = f.to_frame()
    assert row["pushoff_Ns"].iloc[0] == f.pushoff_Ns


def _write_opensim(path, pct, knee_deg, T2):
    osim = pytest.importorskip("opensim")
    t = osim.TimeSeriesTable()
    t.setColumnLabels(["knee_angle_r"])
    for p, k in zip(pct, knee_deg, strict=True):  # gait2392's sign (flexion negative) and radians
        t.appendRow(float(p) / 100.0 * T2, osim.RowVector([-math.radians(float(k))]))
    t.addTableMetaDataString("inDegrees", "no")
    osim.STOFileAdapter.write(t, str(path))


def test_knee_curve_files_round_trip(child_true, child_fit, tmp_path):
    from mjgait.viz.export import export_cycle

    model = model_knee_curve(child_fit.gait)
    truth = model_knee_curve(child_true)
    files = {}
    for suffix in (".mot", ".csv"):
        files[suffix] = export_cycle(child_true, tmp_path / f"ours{suffix}")
    bare = tmp_path / "bare.csv"  # two bare columns, % cycle and flexion
    bare.write_text("".join(f"{p:.10g},{k:.10g}\n" for p, k in zip(truth.pct, truth.knee_deg, strict=True)))
    files["bare"] = bare
    try:
        _write_opensim(tmp_path / "opensim.mot", truth.pct, truth.knee_deg, 2.0 * child_true.step.step_time_s)
        files["opensim"] = tmp_path / "opensim.mot"
    except pytest.skip.Exception:
        pass
    for name, path in files.items():
        curve = read_knee_curve(path)
        c = compare(curve, model)
        assert c.rms_swing_deg < 1e-3, (name, c)
        assert abs(c.peak_diff_deg) < 1e-3 and abs(c.peak_timing_diff_pct) < 1e-2, (name, c)
        assert curve.flipped == (name == "opensim") and curve.in_degrees == (name != "opensim")
    # a different gait is told apart: the comparison is not blind
    other = model_knee_curve(find_gait(CHILD.replace(crouch_deg=15.0)))
    assert compare(other, model).rms_swing_deg > 1.0


def test_each_lever_dose_against_a_direct_solve(adult_fit):
    f = adult_fit
    assert f.reached, f.reason
    dkfs0 = f.measures["delta_kfs_deg"]
    target = Target("delta_kfs_deg", dkfs0 + 4.0, "deg")
    iset = interventions(f, target=target, with_reference=False)
    # a lever with per_stop_rule runs once per knee stop rule (KNEE_STOP_RULES), each row naming its rule
    runs = [(lv, rule, changes) for lv in LEVERS
            for rule, changes in (KNEE_STOP_RULES.items() if lv.per_stop_rule else [("", {})])]
    names = [f"{lv.name} ({rule})" if rule else lv.name for lv, rule, _ in runs]
    assert [r.lever for r in iset.rows] == names
    for row, (lever, rule, changes) in zip(iset.rows, runs, strict=True):
        assert row.reached, (row.lever, row.reason)
        assert row.stop_rule == rule
        assert row.dose * lever.sign == pytest.approx(row.value - getattr(f.params, lever.param))
        g = find_gait(f.params.replace(**lever.fixed, **changes, **{lever.param: row.value}))
        assert g.stable, (row.lever, g.reason)
        assert abs(g.measures["delta_kfs_deg"] - target.value) < 1e-3, row.lever
        assert row.delta_kfs_deg == pytest.approx(g.measures["delta_kfs_deg"], abs=1e-3)
        assert row.speed_m_s == pytest.approx(g.measures["speed_m_s"], rel=1e-6)
        assert row.work_J_per_step > 0.0
    frame = iset.to_frame()
    assert list(frame["lever"]) == names


def test_clearance_target_and_the_knee_stop_hook(adult_fit, monkeypatch):
    import mjgait.patient.levers as lv

    target = Target("foot_clearance_mm", adult_fit.measures["foot_clearance_mm"] + 0.5, "mm")
    monkeypatch.setattr(lv, "KNEE_STOP_RULES", {"crouch": {}, "other": {}})
    iset = interventions(adult_fit, target=target, levers=(_lever("knee flexion pulse"),), with_reference=False)
    assert [r.lever for r in iset.rows] == ["knee flexion pulse (crouch)", "knee flexion pulse (other)"]
    row = iset.rows[0]
    assert row.reached, row.reason
    g = find_gait(adult_fit.params.replace(knee_pulse_start_pct=0.0, knee_pulse_end_pct=30.0, knee_pulse_Nm=row.value))
    assert abs(g.measures["foot_clearance_mm"] - target.value) < 1e-3


def test_default_target_is_the_upright_walker(child_fit):
    iset = interventions(child_fit, levers=(_lever("knee velocity at toe-off"),))
    ref = iset.reference
    assert ref is not None and ref.gait is not None and ref.gait.stable
    assert ref.fit.params.crouch_deg == 0.0
    assert ref.fit.params.leg_length_m == pytest.approx(CHILD.leg_length_m)
    for k in ("speed_m_s", "step_length_m"):
        assert ref.gait.measures[k] == pytest.approx(child_fit.measures[k], rel=1e-5)
    assert iset.target.measure == "delta_kfs_deg"
    assert iset.target.value == ref.gait.measures["delta_kfs_deg"]
    row = iset.rows[0]
    if not row.reached:  # the closest stable gait is a real one, and the reason says what stopped it
        assert row.reason
        g = find_gait(child_fit.params.replace(knee_omega0_rad_s=row.value))
        assert g.stable and g.measures["delta_kfs_deg"] == pytest.approx(row.delta_kfs_deg, abs=1e-3)
    else:
        assert abs(row.delta_kfs_deg - iset.target.value) < 1e-3


# --- the command line -------------------------------------------------------------------------------

def _cli(argv, capsys):
    from mjgait.cli.patient import main

    rc = main(argv, prog="mjgait patient")
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def no_simulation(monkeypatch):
    import mjgait.patient.fitting as fitting

    def refuse(*a, **k):
        raise AssertionError("simulated before the input was checked")

    monkeypatch.setattr(fitting, "fit", refuse)
    monkeypatch.setattr(fitting, "gait_at", refuse)
    monkeypatch.setattr("mjgait.gait.continuation.find_gait", refuse)


def _bad_files(tmp_path):
    nok = tmp_path / "noknee.mot"
    nok.write_text("ik\nversion=1\nnRows=2\nnColumns=2\ninDegrees=yes\nendheader\ntime\thip_flexion_r\n0\t1\n1\t2\n")
    pct = tmp_path / "pct.csv"
    pct.write_text("pct,knee_deg\n0,5\n50,10\n120,60\n")
    return nok, pct


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, no_simulation):
    nok, pct = _bad_files(tmp_path)
    base = ["--crouch", "20", "--speed", "0.7", "--step-length", "0.5"]
    cases = {
        "Froude": ["--crouch", "20", "--speed", "3.2", "--step-length", "0.5"],  # v^2/(g L) = 1.05
        "knee column": base + ["--knee-curve", str(nok)],
        "% cycle": base + ["--knee-curve", str(pct)],
        "height_m": base + ["--height", "3.1", "--mass", "28"],
        "mass_kg": base + ["--height", "1.3", "--mass", "2"],
        "--report": base + ["--report", str(tmp_path / "r.docx")],
    }
    for word, argv in cases.items():
        rc, out, err = _cli(argv, capsys)
        assert rc == 2, (word, err)
        assert len(err.strip().splitlines()) == 1 and word in err, (word, err)
        assert out == ""
    with pytest.raises(PatientError):
        Patient(20.0, 0.7, 0.5, height_m=1.3)
    with pytest.raises(KneeCurveError, match="0-100"):
        read_knee_curve(pct)


def test_unreachable_gait_is_exit_1_naming_the_range(capsys):
    # fast for this body (Froude number 0.23 < 1: possible in principle), no stable gait of 15 deg reaches it
    rc, out, err = _cli(["--crouch", "15", "--speed", "1.5", "--step-length", "0.75"], capsys)
    assert rc == 1, err
    line = err.strip()
    assert len(line.splitlines()) == 1 and "no stable gait" in line and "span speed" in line, line
    assert "NOT fitted" in out


def test_cli_outputs(adult_fit, tmp_path, capsys):
    m = adult_fit.patient
    js, rep = tmp_path / "p.json", tmp_path / "p.html"
    curve = tmp_path / "k.csv"
    from mjgait.viz.export import export_cycle

    export_cycle(adult_fit.gait, curve)
    rc, out, err = _cli(["--crouch", "15", "--speed", repr(m.speed_m_s), "--step-length", repr(m.step_length_m),
                         "--levers", "knee-pulse", "--target", "clearance_mm=2.5", "--knee-curve", str(curve),
                         "--json", str(js), "--report", str(rep)], capsys)
    assert rc == 0, err
    d = json.loads(js.read_text())
    assert set(d["fit"]) >= {"pushoff_Ns", "hip_k_Nm_per_rad", "residual", "params"}
    assert d["fit"]["pushoff_Ns"] == pytest.approx(ADULT.pushoff_Ns, rel=1e-3)
    assert d["predicted"]["speed_m_s"] == pytest.approx(m.speed_m_s, rel=1e-5)
    assert d["knee_curve"]["rms_swing_deg"] < 1e-3
    # the knee pulse lever runs once per knee stop rule (KNEE_STOP_RULES), the default rule first
    assert [r["stop_rule"] for r in d["interventions"]] == list(KNEE_STOP_RULES)
    row = d["interventions"][0]
    assert set(row) >= {"lever", "param", "dose", "unit", "target", "reached", "delta_kfs_deg", "foot_clearance_mm",
                        "speed_m_s", "work_J_per_step", "reason"}
    assert row["target"] == 2.5 and row["lever"] == "knee flexion pulse (crouch)"
    assert "knee flexion pulse" in out and "interventions" in out
    page = rep.read_text()
    assert page.startswith("<!DOCTYPE html>") and "<svg" in page and "http" not in page.split("<svg", 1)[0]
    result = PatientResult(adult_fit, None, read_knee_curve(curve))
    pdf = write_report(tmp_path / "p.pdf", result)
    assert pdf.read_bytes().startswith(b"%PDF")
    assert np.isfinite(result.comparison.rms_swing_deg)

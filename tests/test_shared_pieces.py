"""The pieces that exist once: the torque fields' template, the range text, the outcome decider,
the bisection, json_safe, the figure saver and the output-folder probe."""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from mjgait.walker.params import TORQUE_JOINTS, TORQUE_TEMPLATE, WalkerParams, range_text


def test_torque_fields_follow_the_template_exactly_as_written_out_before() -> None:
    """Names, order, defaults, types and metadata of every field, hashed: the value is that of the
    hand-written fields before the template (any change to one field changes it). The toe's
    description alone was shortened since (its range, unit and default are checked here). The classic
    walkers' fields (slope_deg, straight_leg), the contact rules (knee_stop, heel_strike) and the heel strike's
    trailing knee (trailing_knee_at_heel_strike) came after, and stand outside the hash, as does the push-off's
    description, which now says when a push-off of 0 is allowed (its range, unit and default are checked)."""
    fields = dataclasses.fields(WalkerParams)
    later = ("slope_deg", "straight_leg", "knee_stop", "heel_strike", "trailing_knee_at_heel_strike")
    assert len(fields) == 57 and set(later) <= {f.name for f in fields}
    rows = [(f.name, f.default, f.type, dict(f.metadata)) for f in fields
            if f.name not in ("toe_forward_m", "pushoff_Ns", *later)]
    assert hashlib.sha256(repr(rows).encode()).hexdigest() == \
        "52b986a7bab5632a09d6f1e7ea1646baa78e2eece8576ba1da27d88cc432e1ce"
    po = WalkerParams.__dataclass_fields__["pushoff_Ns"]
    assert (po.default, po.metadata["range"], po.metadata["unit"]) == (40.0, (0.0, 400.0, True, False), "N s")
    toe = WalkerParams.__dataclass_fields__["toe_forward_m"]
    assert (toe.default, toe.metadata["range"], toe.metadata["unit"]) == (0.16, (-1.0, 1.0, False, False), "m")
    names = [f.name for f in fields]
    torque = [f"{j}_{suffix}" for j in TORQUE_JOINTS for suffix, *_ in TORQUE_TEMPLATE]
    i = names.index("gravity_m_s2") + 1
    assert names[i:i + 27] == torque
    assert names[i + 27:] == ["torque_ref_swing_s", "knee_omega0_rad_s", "slope_deg", "straight_leg", "knee_stop",
                              "heel_strike", "trailing_knee_at_heel_strike"]
    f = WalkerParams.__dataclass_fields__["stance_hip_k_Nm_per_rad"]
    assert f.metadata == {"range": (-1000.0, 1000.0, False, False), "unit": "N m/rad",
                          "doc": "stance hip: spring -k (angle - neutral)."}
    assert WalkerParams(swing_hip_pulse_Nm=3.0).to_dict()["swing_hip_pulse_Nm"] == 3.0


def test_range_text_one_function_two_forms() -> None:
    assert range_text("crouch_deg") == "[0, 60) deg"
    assert range_text("crouch_deg", "DEG") == "0 <= DEG < 60 deg"
    assert range_text("pushoff_Ns", "NS") == "0 < NS <= 400 N s"


def test_final_status_decides_once_and_settles_gaits_of_other_solvers() -> None:
    from mjgait.gait.periodic import final_status

    assert final_status("ok", periodic=True, stable=True) == ("ok", "")
    assert final_status("ok", periodic=False, stable=False) == ("not_converged", "solver returned no periodic gait")
    assert final_status("ok", periodic=True, stable=False, floquet_abs=[1.25, 0.5]) == \
        ("unstable", "largest Floquet multiplier magnitude 1.25 >= 1")
    assert final_status("fall", periodic=False, stable=False) == ("fall", "fall")
    settled = ("unstable", "a Floquet multiplier lies outside the unit circle")
    assert final_status(*settled[:1], periodic=True, stable=False, reason=settled[1]) == settled


def test_a_solved_gait_carries_its_final_status() -> None:
    """gait_record's classification changes nothing on gaits of solve_gait: the status is decided once."""
    from mjgait.gait.continuation import find_gait
    from mjgait.gait.record import gait_record

    for p in (WalkerParams(), WalkerParams(crouch_deg=45.0)):  # the nominal gait and no gait at all
        g = find_gait(p, engine="analytic")
        rec, own = gait_record(g), gait_record(g, classify=False)
        assert rec["status"] == own["status"] == g.status
        assert rec["reason"] == (g.reason or ("" if g.status == "ok" else g.status))


def test_walk_study_row_is_the_gait_record() -> None:
    """The walk studies' gait columns equal what they were built from before (the gait's fields)."""
    from mjgait.gait.continuation import find_gait
    from mjgait.studies.experiments.walks import _gait_row

    for p in (WalkerParams(), WalkerParams(crouch_deg=45.0)):
        g = find_gait(p, engine="analytic")
        ok = g.periodic and g.fixed_point is not None
        m = g.measures if ok else {}
        old = {"periodic": bool(g.periodic), "stable": bool(g.stable) if ok else False,
               "floquet_max": max(g.floquet_abs, default=math.nan) if ok else math.nan,
               "floquet_smooth": m.get("floquet_smooth"), "delta_kfs_deg": m.get("delta_kfs_deg", math.nan),
               "foot_clearance_mm": m.get("foot_clearance_mm", math.nan), "speed_m_s": m.get("speed_m_s", math.nan),
               "gait_status": str(g.status), "reason": g.reason or ""}
        new = _gait_row(g)
        assert list(new) == list(old)
        for k, v in old.items():
            assert new[k] == v or (isinstance(v, float) and math.isnan(v) and math.isnan(new[k])), k


def test_bisection_generator_and_driver() -> None:
    from mjgait.gait.bisect import bisect, bisection

    good, bad = bisect(lambda x: x < 0.3, 0.0, 1.0, 1e-3)
    assert good < 0.3 <= bad and bad - good <= 1e-3
    good, bad = bisect(lambda x: x > 0.3, 1.0, 0.0, 1e-3)  # either order
    assert bad <= 0.3 < good and good - bad <= 1e-3
    search = bisection(0.0, 1.0, 0.15, midpoint=lambda a, b: round(0.5 * (a + b), 1))
    tried = [next(search)]
    with pytest.raises(StopIteration) as stop:
        while True:
            tried.append(search.send(True))
    assert tried == [0.5, 0.8, 0.9] and stop.value.value == (0.9, 1.0)


def test_json_safe_strings_keys_and_numpy() -> None:
    from mjgait.gait.record import json_safe

    out = json_safe({1: np.float64(np.nan), "a": (np.int64(3), np.bool_(True), np.array([1.5, np.inf]))})
    assert out == {"1": None, "a": [3, True, [1.5, None]]}
    assert type(out["a"][0]) is int and type(out["a"][1]) is bool


def test_json_safe_arrays_in_one_pass_equal_element_by_element() -> None:
    """Numeric arrays take a one-pass path (tolist); it must give what the element-by-element rule gives:
    the same nesting, values and Python types, non-finite floats as None."""
    import math

    from mjgait.gait.record import json_safe

    def one_by_one(x):
        if isinstance(x, (list, tuple, np.ndarray)):
            return [one_by_one(v) for v in x]
        if isinstance(x, (np.floating, float)):
            return float(x) if math.isfinite(float(x)) else None
        return int(x) if isinstance(x, np.integer) else bool(x) if isinstance(x, np.bool_) else x

    def types(x):
        return [types(v) for v in x] if isinstance(x, list) else type(x)

    a = np.random.default_rng(1).normal(size=(5, 4))
    a[1, 2], a[3, 0], a[4, 3] = np.nan, np.inf, -np.inf
    for x in (a, a.astype(np.float32), a[:, 0], np.arange(6).reshape(2, 3), np.arange(3, dtype=np.uint8),
              np.array([True, False]), np.zeros((0, 3)), a[np.isfinite(a)]):
        got, want = json_safe(x), one_by_one(x)
        assert got == want and types(got) == types(want), x


def test_save_figure_is_atomic(tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from mjgait.infra.outputs import save_figure

    target = tmp_path / "f.png"
    target.write_bytes(b"old")

    class Broken(Figure):
        def savefig(self, fname, **kw):
            Path(fname).write_bytes(b"half")
            raise RuntimeError("writer died")

    with pytest.raises(RuntimeError):
        save_figure(Broken(), target)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["f.png"]
    fig = Figure(figsize=(1, 1))
    fig.subplots().plot([0, 1])
    assert save_figure(fig, target) == target and target.read_bytes()[:4] == b"\x89PNG"


def test_probe_out_dir(tmp_path: Path) -> None:
    from mjgait.infra.outputs import probe_out_dir

    f = tmp_path / "file"
    f.write_text("x")
    assert probe_out_dir(str(tmp_path / "new" / "deeper"), "--out") is None
    assert not (tmp_path / "new").exists()  # nothing created
    assert "empty" in probe_out_dir("", "--out")
    assert "not a folder" in probe_out_dir(str(f), "--out")
    assert "not a folder" in probe_out_dir(str(f / "below"), "--out")

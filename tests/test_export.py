"""Export of one gait cycle: 101 rows, CSV and OpenSim .mot with a valid header."""

from __future__ import annotations

import csv

import numpy as np
import pytest


@pytest.fixture(scope="module")
def gait(synthetic_gait):
    return synthetic_gait(22.5, dkfs_deg=12.0)


def test_csv_has_101_rows_and_the_angles(tmp_path, gait):
    from mjgait.gait.measures import cycle_angles
    from mjgait.viz.export import export_cycle

    out = export_cycle(gait, tmp_path / "g.csv")
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 101
    pct = np.array([float(r["pct"]) for r in rows])
    assert np.allclose(pct, np.arange(101))
    ca = cycle_angles(gait.step, n=101)
    # printed with 8 significant digits
    for col, key in (("knee_angle_r_deg", "knee_deg"), ("thigh_angle_r_deg", "thigh_deg"),
                     ("shank_angle_r_deg", "shank_deg"), ("hip_flexion_r_deg", "hip_deg")):
        assert np.allclose([float(r[col]) for r in rows], ca[key], atol=1e-5)
    # the left leg is the right leg half a cycle later
    kr = np.array([float(r["knee_angle_r_deg"]) for r in rows])
    kl = np.array([float(r["knee_angle_l_deg"]) for r in rows])
    assert np.allclose(kl[:50], kr[50:100])
    # time runs over two steps
    assert float(rows[-1]["time_s"]) == pytest.approx(2 * gait.step.step_time_s, rel=1e-7)


def test_csv_headers_carry_units(tmp_path, gait):
    from mjgait.viz.export import export_cycle

    out = export_cycle(gait, tmp_path / "g.csv")
    head = out.read_text().splitlines()[0].split(",")
    assert head[:3] == ["time_s", "pct", "hip_flexion_r_deg"]
    assert {"knee_angle_l_deg", "shank_angle_l_deg", "pelvis_tx_m", "pelvis_ty_m", "com_x_m", "com_y_m"} <= set(head)
    assert len(set(head)) == len(head)


def test_com_is_the_mass_weighted_mean_of_the_bodies(gait):
    """com_x/com_y against a sum over segment_points' named CoMs (another code path) of the exported rows."""
    from mjgait.viz.export import cycle_table
    from mjgait.walker.geometry import segment_points

    p = gait.step.params
    cols = cycle_table(gait)
    q = np.column_stack([cols["pelvis_tx"], cols["pelvis_ty"]] + [np.radians(cols[f"{s}_angle_{side}"])
                                                                  for side in "rl" for s in ("thigh", "shank")])
    pts = segment_points(q, p)
    num = p.upper_body_mass_kg * pts["hip"]
    for leg in ("st", "sw"):
        num = num + (p.thigh_mass_kg * pts[f"thigh_com_{leg}"] + p.shank_mass_kg * pts[f"shank_com_{leg}"]
                     + p.foot_mass_kg * pts[f"foot_com_{leg}"])
    com = num / p.total_mass_kg
    # the same sums in another order: 1e-12 m is rounding, far below any physical meaning
    assert np.allclose(cols["com_x"], com[:, 0], rtol=0, atol=1e-12)
    assert np.allclose(cols["com_y"], com[:, 1], rtol=0, atol=1e-12)
    # all leg masses hang below the hip; the CoM stays within a foot length of it in x
    assert np.all(cols["com_y"] < cols["pelvis_ty"] - 0.05)
    assert np.all(np.abs(cols["com_x"] - cols["pelvis_tx"]) < 0.1)


def test_mot_header_valid(tmp_path, gait):
    from mjgait.viz.export import export_cycle, read_mot

    out = export_cycle(gait, tmp_path / "walk.mot")
    lines = out.read_text().splitlines()
    assert lines[0] == "walk"
    i = lines.index("endheader")
    head = dict(ln.split("=", 1) for ln in lines[1:i])
    assert head["version"] == "1" and head["inDegrees"] == "yes"
    names = lines[i + 1].split("\t")
    assert names[0] == "time"
    body = lines[i + 2:]
    assert int(head["nRows"]) == len(body) == 101
    assert int(head["nColumns"]) == len(names) == len(body[0].split("\t"))
    h, n2, data = read_mot(out)
    assert n2 == names and data.shape == (101, len(names))
    assert np.all(np.diff(data[:, 0]) > 0)  # time strictly increasing


def test_wrong_suffix_rejected(tmp_path, gait):
    from mjgait.viz.export import export_cycle

    with pytest.raises(ValueError, match=r"\.csv or \.mot"):
        export_cycle(gait, tmp_path / "g.txt")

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
    for col, key in (("knee_angle_r", "knee_deg"), ("thigh_angle_r", "thigh_deg"),
                     ("shank_angle_r", "shank_deg"), ("hip_flexion_r", "hip_deg")):
        assert np.allclose([float(r[col]) for r in rows], ca[key], atol=1e-5)
    # the left leg is the right leg half a cycle later
    kr = np.array([float(r["knee_angle_r"]) for r in rows])
    kl = np.array([float(r["knee_angle_l"]) for r in rows])
    assert np.allclose(kl[:50], kr[50:100])
    # time runs over two steps
    assert float(rows[-1]["time"]) == pytest.approx(2 * gait.step.step_time_s, rel=1e-7)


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

"""The .osim model against OpenSim itself, and its XML against mjgait's geometry.

The first tests read the written XML with the standard library (no opensim needed);
the rest load it with the ``opensim`` package (``pip install mjgait[opensim]``),
play the exported .mot on it and compare mass, centre of mass and segment endpoints
with mjgait's own kinematics.

Tolerances: the .mot prints 8 decimals (5e-9 deg or m of rounding per value, i.e.
below 1e-8 m at any point of a 1 m leg) and the CSV 8 significant digits (below
1e-7 m for |x| < 2 m), so a correct model agrees with mjgait to about 1e-7 m. The
tests demand 1e-6 m: ten times the rounding, and well within the 1 mm asked of the
model, while a foot CoM with the wrong vertical sign would move the whole-body CoM
by 0.45 mm and would pass a 1 mm test.
"""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mjgait.walker.params import WalkerParams

#: see the module docstring: 10 x the export's rounding, far below 1 mm
POS_TOL_M = 1e-6


def _vec(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split()])


def test_model_xml_masses_coordinates_and_sole(tmp_path):
    from mjgait.viz.opensim_model import BODIES, COORDINATES, N_SOLE_SPHERES, SOLE_SPHERE_RADIUS_M, write_osim

    p = WalkerParams(crouch_deg=10.0)
    root = ET.parse(write_osim(p, tmp_path / "w.osim")).getroot()
    assert root.tag == "OpenSimDocument" and root.get("Version").startswith("4")
    bodies = {b.get("name"): b for b in root.iter("Body")}
    assert tuple(bodies) == BODIES
    # masses are written with repr(): exact, so the sum matches to rounding of the additions
    total = sum(float(b.findtext("mass")) for b in bodies.values())
    assert total == pytest.approx(p.total_mass_kg, rel=1e-12)
    assert [c.get("name") for c in root.iter("Coordinate")] == list(COORDINATES)
    assert _vec(root.find("Model/gravity").text) == pytest.approx([0.0, -p.gravity_m_s2, 0.0])
    for b in bodies.values():  # a valid inertia: non-negative, triangle inequality
        ixx, iyy, izz = _vec(b.findtext("inertia"))[:3]
        assert min(ixx, iyy, izz) >= 0 and ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy
    assert _vec(bodies["thigh_r"].findtext("inertia"))[2] == p.thigh_inertia_kgm2
    assert _vec(bodies["foot_l"].findtext("mass_center"))[:2] == pytest.approx(
        [p.foot_com_forward_m, -p.foot_com_down_m], abs=1e-15)
    # each sole sphere touches the arc from inside: its farthest point from the arc centre is on the arc,
    # the first at the heel end and the last at the toe end
    spheres = [s for s in root.iter("ContactSphere") if s.findtext("socket_frame") == "/bodyset/foot_r"]
    assert len(spheres) == N_SOLE_SPHERES
    centre = np.array([p.foot_centre_forward_m, p.foot_centre_up_m])
    ends = []
    for s in spheres:
        c = _vec(s.findtext("location"))[:2]
        r = float(s.findtext("radius"))
        assert r == SOLE_SPHERE_RADIUS_M
        d = c - centre
        ends.append(centre + d / np.linalg.norm(d) * (np.linalg.norm(d) + r))
        assert np.linalg.norm(ends[-1] - centre) == pytest.approx(p.foot_radius_m, abs=1e-12)
    assert ends[0] == pytest.approx(p.heel_foot_frame, abs=1e-12)
    assert ends[-1] == pytest.approx(p.toe_foot_frame, abs=1e-12)


def test_write_osim_rejects_other_suffixes(tmp_path):
    from mjgait.viz.opensim_model import write_osim

    with pytest.raises(ValueError, match=r"\.osim"):
        write_osim(None, tmp_path / "w.xml")


# --- against OpenSim ---------------------------------------------------------------------

@pytest.fixture(scope="module", params=[0.0, 22.5], ids=["nominal", "crouch22.5"])
def played(request, tmp_path_factory):
    """A solved analytic gait written as .osim, .mot and .csv, and every .mot row played on the model in OpenSim.

    Returns a dict: params, model total mass per row, OpenSim CoM (n, 2), the CSV's com (n, 2), the
    configuration of each row in mjgait's coordinates (n, 6), and OpenSim's ankle, knee and toe
    positions of both legs (n, 2) each.
    """
    osim = pytest.importorskip("opensim")
    from mjgait import find_gait
    from mjgait.viz.export import export_cycle
    from mjgait.viz.opensim_model import COORDINATES, write_osim

    p = WalkerParams(crouch_deg=request.param)
    gait = find_gait(p, engine="analytic")
    assert gait.periodic, gait.reason
    d = tmp_path_factory.mktemp(f"osim{request.param:g}")
    model_path = write_osim(p, d / "walker.osim")
    mot = export_cycle(gait, d / "walk.mot")
    with open(export_cycle(gait, d / "walk.csv")) as f:
        rows = list(csv.DictReader(f))
    com_csv = np.array([[float(r["com_x_m"]), float(r["com_y_m"])] for r in rows])

    model = osim.Model(str(model_path))
    state = model.initSystem()
    table = osim.TimeSeriesTable(str(mot))  # OpenSim's own reader of the .mot
    labels = list(table.getColumnLabels())
    assert set(COORDINATES) <= set(labels)
    in_degrees = table.getTableMetaDataAsString("inDegrees") == "yes"
    cs = model.getCoordinateSet()
    toe = osim.Vec3(*p.toe_foot_frame, 0.0)
    out = {k: [] for k in ("mass", "com", "q", "ankle_r", "ankle_l", "knee_r", "toe_r", "toe_l")}
    for i in range(table.getNumRows()):
        row = table.getRowAtIndex(i)
        val = {name: row[labels.index(name)] for name in COORDINATES}
        for name in COORDINATES:
            coord = cs.get(name)
            rot = coord.getMotionType() == osim.Coordinate.Rotational
            coord.setValue(state, math.radians(val[name]) if rot and in_degrees else val[name], False)
        model.realizePosition(state)
        out["mass"].append(model.getTotalMass(state))
        c = model.calcMassCenterPosition(state)
        out["com"].append([c.get(0), c.get(1)])
        bs = model.getBodySet()
        for side in "rl":
            a = bs.get(f"foot_{side}").getPositionInGround(state)
            out[f"ankle_{side}"].append([a.get(0), a.get(1)])
            t = bs.get(f"foot_{side}").findStationLocationInGround(state, toe)
            out[f"toe_{side}"].append([t.get(0), t.get(1)])
        k = bs.get("shank_r").getPositionInGround(state)
        out["knee_r"].append([k.get(0), k.get(1)])
        # mjgait's coordinates: right leg in the stance slots, left in the swing slots
        out["q"].append([val["pelvis_tx"], val["pelvis_ty"],
                         math.radians(val["hip_flexion_r"]), math.radians(val["hip_flexion_r"] - val["knee_angle_r"]),
                         math.radians(val["hip_flexion_l"]), math.radians(val["hip_flexion_l"] - val["knee_angle_l"])])
    res = {k: np.array(v) for k, v in out.items()}
    res.update(params=p, com_csv=com_csv, crouch=request.param)
    return res


def test_opensim_total_mass(played):
    # masses are copied exactly; only the additions round
    assert np.allclose(played["mass"], played["params"].total_mass_kg, rtol=1e-9, atol=0)


def test_opensim_com_matches_the_export(played):
    err = np.abs(played["com"] - played["com_csv"]).max()
    print(f"crouch {played['crouch']:g}: largest |CoM(OpenSim) - CoM(export)| = {err:.3g} m")
    assert err < POS_TOL_M
    # the rows do move: the CoM advances by two step lengths, so the check is not of one pose
    assert played["com"][-1, 0] - played["com"][0, 0] > 1.0


def test_opensim_endpoints_match_mjgait(played):
    """Knee, ankle and toe positions: catch sign errors (knee axis, foot orientation) a CoM check could hide."""
    from mjgait.walker.geometry import segment_points

    pts = segment_points(played["q"], played["params"])
    for osim_key, key in (("knee_r", "knee_st"), ("ankle_r", "ankle_st"), ("ankle_l", "ankle_sw"),
                          ("toe_r", "toe_st"), ("toe_l", "toe_sw")):
        assert np.abs(played[osim_key] - pts[key]).max() < POS_TOL_M, osim_key
    # the stance foot is on the floor at initial contact (row 0): the model's floor is mjgait's y = 0
    p = played["params"]
    sole_low = pts["centre_st"][0, 1] - p.foot_radius_m
    assert abs(sole_low) < 1e-6

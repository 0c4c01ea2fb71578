"""The MuJoCo walker model: names, inertial properties and geometry from WalkerParams, maps."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjgait.engines.mujoco.model import LEGS, WalkerModel, build_model, unused_features, walker_model
from mjgait.walker.params import WalkerParams

#: a parameter set away from the defaults, so that a number copied into the XML by
#: hand instead of derived from WalkerParams shows up
ODD = WalkerParams(crouch_deg=12.5, hip_k_Nm_per_rad=3.0, thigh_mass_kg=9.1,
                   shank_inertia_kgm2=0.065, shank_length_m=0.47, foot_com_forward_m=0.045,
                   gravity_m_s2=9.7)

OBJECTS = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody", mujoco.mjtObj.mjOBJ_JOINT: "njnt", mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite", mujoco.mjtObj.mjOBJ_EQUALITY: "neq",
    mujoco.mjtObj.mjOBJ_TENDON: "ntendon",
    mujoco.mjtObj.mjOBJ_CAMERA: "ncam", mujoco.mjtObj.mjOBJ_LIGHT: "nlight",
}


@pytest.fixture(scope="module")
def wm() -> WalkerModel:
    return WalkerModel(ODD)


def test_every_element_is_named(wm: WalkerModel) -> None:
    m = wm.model
    for obj, count in OBJECTS.items():
        for i in range(getattr(m, count)):
            if obj == mujoco.mjtObj.mjOBJ_BODY and i == 0:
                continue  # the world body
            assert mujoco.mj_id2name(m, obj, i), f"{obj.name} {i} has no name"


def test_named_elements_exist(wm: WalkerModel) -> None:
    m = wm.model
    names = {
        mujoco.mjtObj.mjOBJ_BODY: ["pelvis"] + [f"{lg}_{b}" for lg in LEGS
                                                for b in ("thigh", "shank", "foot")],
        mujoco.mjtObj.mjOBJ_JOINT: ["rootx", "rootz"] + [f"{lg}_{j}" for lg in LEGS
                                                         for j in ("hip", "knee", "ankle")],
        mujoco.mjtObj.mjOBJ_GEOM: ["floor", "pelvis_geom"] + [f"{lg}_{g}" for lg in LEGS
                                                            for g in ("thigh_geom", "shank_geom",
                                                                      "arc", "toe")],
        mujoco.mjtObj.mjOBJ_SITE: ["hip"] + [f"{lg}_{s}" for lg in LEGS
                                             for s in ("knee_site", "ankle_site", "toe_site", "heel_site",
                                                       "arc_centre")],
        mujoco.mjtObj.mjOBJ_EQUALITY: [f"{lg}_{j}_lock" for lg in LEGS for j in ("knee", "ankle")],
        mujoco.mjtObj.mjOBJ_TENDON: ["hip_spring"],
        mujoco.mjtObj.mjOBJ_CAMERA: ["side"],
        mujoco.mjtObj.mjOBJ_LIGHT: ["sun"],
    }
    for obj, lst in names.items():
        for name in lst:
            assert mujoco.mj_name2id(m, obj, name) >= 0, f"no {obj.name} {name!r}"
    assert (m.nq, m.nv) == (8, 8)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def test_inertial_properties_equal_params(wm: WalkerModel) -> None:
    # the compiled model holds the params to rounding (1e-12): MjSpec copies the numbers
    m, p = wm.model, ODD
    tol = 1e-12
    b = wm.pelvis
    assert m.body_mass[b] == pytest.approx(p.upper_body_mass_kg, abs=tol)
    for leg in LEGS:
        i = wm.ids[leg]
        for body, mass, inertia, ipos in (
            (i.thigh, p.thigh_mass_kg, p.thigh_inertia_kgm2, (0.0, -p.thigh_com_m)),
            (i.shank, p.shank_mass_kg, p.shank_inertia_kgm2, (0.0, -p.shank_com_m)),
            (i.foot, p.foot_mass_kg, p.foot_inertia_kgm2, (p.foot_com_forward_m, -p.foot_com_down_m)),
        ):
            assert m.body_mass[body] == pytest.approx(mass, abs=tol)
            # planar: only the inertia about y (the hinge axis) enters the dynamics
            assert m.body_inertia[body, 1] == pytest.approx(inertia, abs=tol)
            np.testing.assert_allclose(m.body_ipos[body, [0, 2]], ipos, atol=tol)
            np.testing.assert_allclose(m.body_iquat[body], [1, 0, 0, 0], atol=tol)
        np.testing.assert_allclose(m.body_pos[i.shank], [0, 0, -p.thigh_length_m], atol=tol)
        np.testing.assert_allclose(m.body_pos[i.foot], [0, 0, -p.shank_length_m], atol=tol)
        assert m.geom_size[i.arc, 0] == pytest.approx(p.foot_radius_m, abs=tol)
        centre = [p.foot_centre_forward_m, 0, p.foot_centre_up_m]
        np.testing.assert_allclose(m.geom_pos[i.arc], centre, atol=tol)
        np.testing.assert_allclose(m.site_pos[i.toe_site][[0, 2]], p.toe_foot_frame, atol=tol)
        assert m.eq_data[i.knee_lock, 0] == pytest.approx(-p.crouch_rad, abs=tol)
        assert m.eq_data[i.ankle_lock, 0] == 0.0
    assert float(np.sum(m.body_mass)) == pytest.approx(p.total_mass_kg, abs=1e-9)
    assert float(np.ravel(m.tendon_stiffness)[0]) == pytest.approx(p.hip_k_Nm_per_rad, abs=tol)
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -p.gravity_m_s2], atol=tol)


def test_toe_sphere_is_tangent_to_the_arc_at_the_toe(wm: WalkerModel) -> None:
    # the toe sphere must touch the arc's circle from inside exactly at the toe point (1e-12 m)
    m, p = wm.model, ODD
    i = wm.ids["right"]
    c = m.geom_pos[i.arc][[0, 2]]
    s = m.geom_pos[i.toe][[0, 2]]
    r = m.geom_size[i.toe, 0]
    assert np.linalg.norm(s - c) + r == pytest.approx(p.foot_radius_m, abs=1e-12)
    toe = np.array(p.toe_foot_frame)
    assert np.linalg.norm(s - toe) == pytest.approx(r, abs=1e-12)


def test_float_readouts_match_mujoco_kinematics(wm: WalkerModel) -> None:
    # the controller's cheap guards use float kinematics from qpos; they must equal
    # MuJoCo's own (rounding, 1e-12 m)
    m = wm.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q6 = np.array([0.3, 0.95, *rng.uniform(-0.6, 0.6, 4)])
        d.qpos[:] = wm.coords_to_qpos(q6, "left")
        d.qpos[wm.ids["right"].ankle_q] = 0.01  # the readouts include the ankle angle
        mujoco.mj_kinematics(m, d)
        for leg in LEGS:
            i = wm.ids[leg]
            np.testing.assert_allclose(wm.arc_centre_xz(d.qpos, leg), d.site_xpos[i.arc_centre_site][[0, 2]],
                                       atol=1e-12)
            np.testing.assert_allclose(wm.toe_xz(d.qpos, leg), d.site_xpos[i.toe_site][[0, 2]], atol=1e-12)
            np.testing.assert_allclose(wm.heel_xz(d.qpos, leg), d.site_xpos[i.heel_site][[0, 2]], atol=1e-12)
            # the foot body's origin is the ankle
            np.testing.assert_allclose(wm.ankle_xz(d.qpos, leg), d.xpos[i.foot][[0, 2]], atol=1e-12)


def test_coordinate_maps_round_trip_and_hip_height(wm: WalkerModel) -> None:
    q6 = np.array([[0.1, 0.97, 0.2, 0.1, -0.3, -0.5], [-0.2, 0.9, -0.1, -0.2, 0.4, 0.1]])
    for stance in LEGS:
        qpos = wm.coords_to_qpos(q6, stance)
        np.testing.assert_array_equal(qpos[:, wm.rootz_q], q6[:, 1])  # hip_y is rootz, the hip height
        np.testing.assert_allclose(wm.qpos_to_coords(qpos, stance), q6, atol=1e-15)
        st = wm.ids[stance]
        # knee qpos = shank - thigh = -flexion
        np.testing.assert_allclose(qpos[:, st.knee_q], q6[:, 3] - q6[:, 2], atol=1e-15)


def test_hip_tendon_is_the_inter_leg_spring(wm: WalkerModel) -> None:
    # torque -k*(thigh_r - thigh_l) on the right hip and the opposite on the left, exactly
    m = wm.model
    d = mujoco.MjData(m)
    d.qpos[wm.ids["right"].hip_q] = 0.3
    d.qpos[wm.ids["left"].hip_q] = -0.2
    mujoco.mj_forward(m, d)
    k = ODD.hip_k_Nm_per_rad
    assert d.qfrc_spring[wm.ids["right"].hip_v] == pytest.approx(-k * 0.5, rel=1e-12)
    assert d.qfrc_spring[wm.ids["left"].hip_v] == pytest.approx(k * 0.5, rel=1e-12)


def test_timestep_option_rescales_locks_and_contacts() -> None:
    m = build_model(WalkerParams(), timestep_s=5e-5)
    assert m.opt.timestep == 5e-5
    np.testing.assert_allclose(m.eq_solref[:, 0], 2 * 5e-5)
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "left_arc")
    np.testing.assert_allclose(m.geom_solref[g], [-0.01 / 5e-5**2, -1 / 5e-5])
    assert walker_model(WalkerParams()) is walker_model(WalkerParams())  # cached
    assert math.isclose(walker_model(WalkerParams()).model.opt.timestep, 1e-4)


def test_only_features_the_model_lacks_are_switched_off():
    D = mujoco.mjtDisableBit
    walker = build_model(WalkerParams())
    every = (D.mjDSBL_ACTUATION | D.mjDSBL_SENSOR | D.mjDSBL_LIMIT | D.mjDSBL_EULERDAMP | D.mjDSBL_MIDPHASE
             | D.mjDSBL_ISLAND)
    assert walker.opt.disableflags & every == every
    other = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='a' range='-1 1' damping='0.1'/><geom size='.1'/></body>"
        "<body><freejoint/><geom size='.1'/></body></worldbody>"
        "<actuator><motor joint='a'/></actuator><sensor><jointpos joint='a'/></sensor></mujoco>")
    assert unused_features(other) == D.mjDSBL_MIDPHASE  # limits, damping, actuator, sensor, two trees

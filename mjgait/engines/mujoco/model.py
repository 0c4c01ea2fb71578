"""The MuJoCo walker: build the MjModel from ``models/scene.xml`` and :class:`WalkerParams`.

The XML holds the structure, the names and the solver settings; every physical
number (masses, inertias, centres of mass, segment lengths, the foot arc, the
toe, the knee lock angle, the hip stiffness, gravity) is written into the
``MjSpec`` here from :class:`~mjgait.walker.params.WalkerParams`, then compiled.

MuJoCo coordinates (8 dofs): ``rootx``, ``rootz`` (the hip's x and height above
the floor, m), then ``hip``, ``knee``, ``ankle`` per leg (rad; hip = thigh angle,
knee = shank - thigh = -knee flexion, ankle = foot - shank = 0 when locked).
The trajectory convention of :mod:`mjgait.results` (``hip_x, hip_y, thigh_st,
shank_st, thigh_sw, shank_sw``) labels legs by role; which MuJoCo leg is the
stance leg is passed as ``stance`` (``"right"`` or ``"left"``).

:class:`WalkerModel` is a readout object: it reports quantities (sole heights,
contact points, energies) and maps coordinates; the decisions are in
:mod:`mjgait.engines.mujoco.controller`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.infra.resources import models_dir
from mjgait.walker.params import WalkerParams
from mjgait.walker.sole import sole_geometry, sole_lowest_world

__all__ = [
    "MODELS_DIR", "SCENE_XML", "WALKER_XML", "LEGS", "TOE_SPHERE_RADIUS_M", "LOCK_INVWEIGHT_DIVISOR",
    "CONTACT_DAMPING_DT", "CONTACT_STIFFNESS_DT2", "LOCK_TIMECONST_DT", "ContactSettings", "CONTACTS",
    "build_spec", "build_model", "unused_features", "WalkerModel", "walker_model", "other_leg",
]

MODELS_DIR = models_dir()
SCENE_XML = MODELS_DIR / "scene.xml"
WALKER_XML = MODELS_DIR / "walker.xml"
LEGS = ("right", "left")

#: radius of the toe sphere, read from the XML (the pivot of the toe phase).
TOE_SPHERE_RADIUS_M = 0.001


def other_leg(leg: str) -> str:
    """The other leg's name (``"right"`` <-> ``"left"``)."""
    if leg not in LEGS:
        raise ValueError(f"leg must be one of {LEGS}, got {leg!r}")
    return "left" if leg == "right" else "right"


#: foot contact reference in MuJoCo's direct form, relative to the timestep:
#: damping = CONTACT_DAMPING_DT / dt, stiffness = CONTACT_STIFFNESS_DT2 / dt^2
#: (models/walker.xml explains both numbers)
CONTACT_DAMPING_DT = 1.0
CONTACT_STIFFNESS_DT2 = 0.01
#: lock (joint equality) time constant in timesteps (2 is the stiffest MuJoCo allows)
LOCK_TIMECONST_DT = 2.0


@dataclass(frozen=True)
class ContactSettings:
    """The three contact settings that decide whether MuJoCo converges to the exact model as dt -> 0
    (docs/model.md, "MuJoCo's soft constraints").

    impratio: MuJoCo's friction-to-normal impedance ratio. A soft friction constraint lets the rolling
        sole creep, and with 1 the creep did not shrink with dt (5 um by mid-stance at dt 1e-4 s,
        15 um at 1.25e-5 s); 100 makes it about 100 times smaller.
    impact_stiffness_dt2: the leading foot's contact stiffness during the heel-strike collision, times
        dt^2 (None: the rolling contact's, :data:`CONTACT_STIFFNESS_DT2`). The heel strike is localised
        half the contact margin deep; a stiffness k corrects that depth within a step, a contact speed
        of about k dt x depth, which with k = 0.01/dt^2 grows as 1/dt. 0: a velocity-level plastic impact.
    toe_radius_m: the toe sphere the foot pivots on (the pivot drifts by the radius x the pivot angle,
        at every dt).
    """

    impratio: float = 1.0
    impact_stiffness_dt2: float | None = None
    toe_radius_m: float = TOE_SPHERE_RADIUS_M

    def impact_stiffness(self, dt: float) -> float:
        """The collision's contact stiffness (1/s^2) at timestep ``dt``."""
        k = CONTACT_STIFFNESS_DT2 if self.impact_stiffness_dt2 is None else self.impact_stiffness_dt2
        return k / dt**2


#: named contact settings: ``"default"`` (the model every study and test uses), ``"convergent"`` (the
#: settings under which the MuJoCo gait converges to the analytic one as dt -> 0, at first order)
CONTACTS: dict[str, ContactSettings] = {
    "default": ContactSettings(),
    "convergent": ContactSettings(impratio=100.0, impact_stiffness_dt2=0.0, toe_radius_m=1e-4),
}


def contact_settings(contacts: str | ContactSettings) -> ContactSettings:
    """``contacts`` as :class:`ContactSettings` (a name of :data:`CONTACTS`, or the settings themselves)."""
    if isinstance(contacts, ContactSettings):
        return contacts
    if contacts not in CONTACTS:
        raise ValueError(f"unknown contact settings {contacts!r}: choose from {', '.join(CONTACTS)}")
    return CONTACTS[contacts]


def build_spec(params: WalkerParams, *, scene: bool = True, timestep_s: float | None = None,
               contacts: str | ContactSettings = "default") -> mujoco.MjSpec:
    """The walker's MjSpec with every physical number taken from ``params``.

    ``scene=True`` loads ``models/scene.xml`` (floor, light, camera) which includes
    ``models/walker.xml``; ``scene=False`` the walker alone (no floor).
    ``timestep_s``: override the XML's timestep; the lock and foot-contact solref
    follow it (:data:`LOCK_TIMECONST_DT`, :data:`CONTACT_DAMPING_DT`,
    :data:`CONTACT_STIFFNESS_DT2`). ``contacts``: :class:`ContactSettings` or a name of
    :data:`CONTACTS` (its impratio and toe sphere radius are set here).
    """
    cs = contact_settings(contacts)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML if scene else WALKER_XML))
    p = params
    # gravity in the walker's frame (x forward along the floor, z up): tilted by the slope, exactly
    # (0, 0, -g) on level ground (WalkerParams.gravity_forward_m_s2 / gravity_down_m_s2)
    spec.option.gravity = np.array([p.gravity_forward_m_s2, 0.0, -p.gravity_down_m_s2])
    if timestep_s is not None:
        if not (0.0 < timestep_s <= 1e-3):
            raise ValueError(f"timestep_s = {timestep_s:g} is out of range: allowed (0, 1e-3] s")
        spec.option.timestep = float(timestep_s)
    dt = float(spec.option.timestep)
    for eq in spec.equalities:
        eq.solref = np.array([LOCK_TIMECONST_DT * dt, 1.0])
    for leg in LEGS:
        for g in (f"{leg}_arc", f"{leg}_toe"):
            spec.geom(g).solref = np.array([-CONTACT_STIFFNESS_DT2 / dt**2, -CONTACT_DAMPING_DT / dt])

    pelvis = spec.body("pelvis")
    pelvis.mass = p.upper_body_mass_kg
    pelvis.ipos = np.zeros(3)
    # rotational inertia of the upper body: irrelevant (the pelvis only translates),
    # tiny but positive because MuJoCo needs one
    pelvis.inertia = np.full(3, 1e-6)

    # visual sizes (not physics)
    thigh_r, shank_r = 0.04, 0.03
    toe_r = float(spec.geom("right_toe").size[0])
    if abs(toe_r - TOE_SPHERE_RADIUS_M) > 1e-12:
        raise RuntimeError("walker.xml toe sphere radius differs from TOE_SPHERE_RADIUS_M")
    if cs != CONTACTS["default"]:  # the default model is the XML's, bit for bit
        spec.option.impratio = float(cs.impratio)
        toe_r = float(cs.toe_radius_m)
        for leg in LEGS:
            spec.geom(f"{leg}_toe").size = np.array([toe_r, 0.0, 0.0])
    R = p.foot_radius_m
    centre = np.array([p.foot_centre_forward_m, 0.0, p.foot_centre_up_m])
    toe = np.array([*p.toe_foot_frame])
    heel = np.array([*p.heel_foot_frame])
    a_toe = p.toe_arc_angle_rad
    toe_sphere = np.array([p.foot_centre_forward_m + (R - toe_r) * math.sin(a_toe), 0.0,
                           p.foot_centre_up_m - (R - toe_r) * math.cos(a_toe)])
    for leg in LEGS:
        thigh = spec.body(f"{leg}_thigh")
        thigh.mass = p.thigh_mass_kg
        thigh.ipos = np.array([0.0, 0.0, -p.thigh_com_m])
        thigh.inertia = np.full(3, max(p.thigh_inertia_kgm2, 1e-9))
        spec.geom(f"{leg}_thigh_geom").fromto = np.array([0, 0, 0, 0, 0, -p.thigh_length_m], float)
        spec.geom(f"{leg}_thigh_geom").size = np.array([thigh_r, 0, 0])

        shank = spec.body(f"{leg}_shank")
        shank.pos = np.array([0.0, 0.0, -p.thigh_length_m])
        shank.mass = p.shank_mass_kg
        shank.ipos = np.array([0.0, 0.0, -p.shank_com_m])
        shank.inertia = np.full(3, max(p.shank_inertia_kgm2, 1e-9))
        spec.geom(f"{leg}_shank_geom").fromto = np.array([0, 0, 0, 0, 0, -p.shank_length_m], float)
        spec.geom(f"{leg}_shank_geom").size = np.array([shank_r, 0, 0])

        foot = spec.body(f"{leg}_foot")
        foot.pos = np.array([0.0, 0.0, -p.shank_length_m])
        foot.mass = p.foot_mass_kg
        foot.ipos = np.array([p.foot_com_forward_m, 0.0, -p.foot_com_down_m])
        foot.inertia = np.full(3, max(p.foot_inertia_kgm2, 1e-9))
        arc = spec.geom(f"{leg}_arc")
        arc.pos = centre.copy()
        arc.size = np.array([R, arc.size[1], 0.0])
        spec.geom(f"{leg}_toe").pos = toe_sphere
        spec.site(f"{leg}_arc_centre").pos = centre.copy()
        spec.site(f"{leg}_toe_site").pos = np.array([toe[0], 0.0, toe[1]])
        spec.site(f"{leg}_heel_site").pos = np.array([heel[0], 0.0, heel[1]])

        knee_lock = spec.equality(f"{leg}_knee_lock")
        data = np.zeros_like(knee_lock.data)
        data[0] = -p.crouch_rad  # knee qpos = -flexion; qpos0 = 0
        knee_lock.data = data
        ankle_lock = spec.equality(f"{leg}_ankle_lock")
        ankle_lock.data = np.zeros_like(ankle_lock.data)

    tendon = spec.tendon("hip_spring")
    stiff = np.zeros_like(tendon.stiffness)
    stiff[0] = p.hip_k_Nm_per_rad
    tendon.stiffness = stiff
    tendon.springlength = np.zeros(2)
    return spec


#: The knee and ankle locks' regulariser scale (``dof_invweight0``) is divided by this
#: after compiling. MuJoCo's soft constraint lets ``(1 - d)/d * invweight0`` times the
#: constraint force through as violation acceleration; with d at its highest allowed
#: value (0.9999) a one-step push-off still bent the locked trailing ankle by 2.3 % of
#: the impulse response. Dividing by 1000 leaves 2e-7. invweight0 has no other use for
#: these dofs (no joint limits, no friction loss), so the physics is unchanged.
LOCK_INVWEIGHT_DIVISOR = 1000.0


def build_model(params: WalkerParams, *, scene: bool = True, timestep_s: float | None = None,
                contacts: str | ContactSettings = "default") -> mujoco.MjModel:
    """Compile :func:`build_spec` (a fresh, uncached model) and stiffen the locks'
    regulariser (see :data:`LOCK_INVWEIGHT_DIVISOR`)."""
    model = build_spec(params, scene=scene, timestep_s=timestep_s, contacts=contacts).compile()
    for leg in LEGS:
        for joint in ("knee", "ankle"):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_{joint}")
            model.dof_invweight0[model.jnt_dofadr[j]] /= LOCK_INVWEIGHT_DIVISOR
    model.opt.disableflags |= unused_features(model)
    return model


def unused_features(model: mujoco.MjModel) -> int:
    """``mjtDisableBit`` flags of the MuJoCo features ``model`` does not use: actuators, sensors,
    joint and tendon limits, damping (the Euler integrator's implicit damping), meshes and height
    fields (the collision midphase), several kinematic trees (constraint islands). Switching
    them off changes no result, bit for bit (the walker has none of them: one tree, no limits,
    no damping), and saves about 12 % of the time of ``mj_step``. Only features the model
    really lacks are switched off."""
    D = mujoco.mjtDisableBit
    flags = 0
    if model.nu == 0:
        flags |= D.mjDSBL_ACTUATION
    if model.nsensor == 0:
        flags |= D.mjDSBL_SENSOR
    if not np.any(model.jnt_limited) and not np.any(model.tendon_limited):
        flags |= D.mjDSBL_LIMIT
    if not np.any(model.dof_damping) and not np.any(model.tendon_damping):
        flags |= D.mjDSBL_EULERDAMP
    if model.nmesh == 0 and model.nhfield == 0:
        flags |= D.mjDSBL_MIDPHASE
    if len(set(model.body_rootid[1:].tolist())) <= 1:
        flags |= D.mjDSBL_ISLAND
    return int(flags)


@dataclass(frozen=True)
class LegIds:
    """Ids of one leg's elements (MuJoCo indices, looked up by name once)."""

    hip_q: int        # qpos address of the hip hinge
    knee_q: int
    ankle_q: int
    hip_v: int        # dof address of the hip hinge
    knee_v: int
    ankle_v: int
    thigh: int        # body ids
    shank: int
    foot: int
    arc: int          # geom ids
    toe: int
    knee_lock: int    # equality ids
    ankle_lock: int
    toe_site: int     # site ids
    heel_site: int
    arc_centre_site: int


class WalkerModel:
    """A compiled walker and its readouts.

    Holds ``model`` (``mujoco.MjModel``) and the ids of every element the
    controller uses (``ids[leg]`` a :class:`LegIds`, ``rootx_q``, ``rootz_q``).
    Geometry readouts work on ``qpos`` directly (pure float arithmetic, no
    ``mj_kinematics``), so they are cheap enough to run every time step.
    """

    def __init__(self, params: WalkerParams, model: mujoco.MjModel | None = None, *,
                 timestep_s: float | None = None, contacts: str | ContactSettings = "default") -> None:
        self.params = params
        #: the contact settings the model was built with (:class:`ContactSettings`)
        self.contacts = contact_settings(contacts)
        self.model = model if model is not None else build_model(params, timestep_s=timestep_s,
                                                                 contacts=self.contacts)
        m = self.model

        def req(obj: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(m, obj, name)
            if i < 0:
                raise KeyError(f"walker model has no {obj.name} named {name!r}")
            return i

        J, B, G, E, S = (mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM,
                         mujoco.mjtObj.mjOBJ_EQUALITY, mujoco.mjtObj.mjOBJ_SITE)
        self.rootx_q = int(m.jnt_qposadr[req(J, "rootx")])
        self.rootz_q = int(m.jnt_qposadr[req(J, "rootz")])
        self.rootx_v = int(m.jnt_dofadr[req(J, "rootx")])
        self.rootz_v = int(m.jnt_dofadr[req(J, "rootz")])
        self.pelvis = req(B, "pelvis")
        self.floor = req(G, "floor")
        self.hip_spring = req(mujoco.mjtObj.mjOBJ_TENDON, "hip_spring")
        self.ids: dict[str, LegIds] = {}
        for leg in LEGS:
            h, k, a = req(J, f"{leg}_hip"), req(J, f"{leg}_knee"), req(J, f"{leg}_ankle")
            self.ids[leg] = LegIds(
                hip_q=int(m.jnt_qposadr[h]), knee_q=int(m.jnt_qposadr[k]), ankle_q=int(m.jnt_qposadr[a]),
                hip_v=int(m.jnt_dofadr[h]), knee_v=int(m.jnt_dofadr[k]), ankle_v=int(m.jnt_dofadr[a]),
                thigh=req(B, f"{leg}_thigh"), shank=req(B, f"{leg}_shank"), foot=req(B, f"{leg}_foot"),
                arc=req(G, f"{leg}_arc"), toe=req(G, f"{leg}_toe"),
                knee_lock=req(E, f"{leg}_knee_lock"), ankle_lock=req(E, f"{leg}_ankle_lock"),
                toe_site=req(S, f"{leg}_toe_site"), heel_site=req(S, f"{leg}_heel_site"),
                arc_centre_site=req(S, f"{leg}_arc_centre"),
            )
        p = params
        # geometry constants for the float readouts
        self._Lt = p.thigh_length_m
        self._Ls = p.shank_length_m
        self._Cx = p.foot_centre_forward_m
        self._Cy = p.foot_centre_up_m
        self._R = p.foot_radius_m
        self.toe_fwd, self.toe_up = p.toe_foot_frame
        self.heel_fwd, self.heel_up = p.heel_foot_frame
        #: the sole's numbers, as :func:`mjgait.walker.sole.sole_lowest_world` takes them
        self.sole = sole_geometry(p)
        #: the toe sphere's centre in the foot frame (forward, up), m: tangent to the arc at its toe end
        R, a_toe = p.foot_radius_m, p.toe_arc_angle_rad
        self.toe_sphere_xz = (p.foot_centre_forward_m + (R - TOE_SPHERE_RADIUS_M) * math.sin(a_toe),
                              p.foot_centre_up_m - (R - TOE_SPHERE_RADIUS_M) * math.cos(a_toe))
        #: stance shank angle at which the rolling contact reaches the toe (rad, < 0)
        self.toe_shank_angle_rad = -p.toe_arc_angle_rad
        self.knee_lock_qpos = -p.crouch_rad
        self.body_ids_of_leg = {leg: (self.ids[leg].thigh, self.ids[leg].shank, self.ids[leg].foot)
                                for leg in LEGS}

    # ------------------------------------------------------------------ mapping
    def coords_to_qpos(self, q: np.ndarray, stance: str) -> np.ndarray:
        """6 role coordinates -> qpos.

        ``q`` (6,) or (n, 6): hip_x, hip_y (m, hip height above the floor),
        thigh_st, shank_st, thigh_sw, shank_sw (rad). Returns (8,) or (n, 8) qpos
        with the ankles at 0 and ``stance`` the MuJoCo leg that is stance.
        """
        return self._map_to_mj(q, stance)

    def coords_to_qvel(self, qd: np.ndarray, stance: str) -> np.ndarray:
        """Time derivatives of the 6 role coordinates (m/s, rad/s) -> qvel (8,) or (n, 8)."""
        return self._map_to_mj(qd, stance)

    def qpos_to_coords(self, qpos: np.ndarray, stance: str) -> np.ndarray:
        """qpos (8,) or (n, 8) -> 6 role coordinates (the ankle angle is added to the
        shank, i.e. the returned shank angle is the foot angle; 0 difference when locked)."""
        return self._map_from_mj(qpos, stance)

    def qvel_to_coords(self, qvel: np.ndarray, stance: str) -> np.ndarray:
        """qvel (8,) or (n, 8) -> time derivatives of the 6 role coordinates."""
        return self._map_from_mj(qvel, stance)

    def _map_to_mj(self, q: np.ndarray, stance: str) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        out = np.zeros(q.shape[:-1] + (self.model.nq,))
        st, sw = self.ids[stance], self.ids[other_leg(stance)]
        out[..., self.rootx_q] = q[..., 0]
        out[..., self.rootz_q] = q[..., 1]
        out[..., st.hip_q] = q[..., 2]
        out[..., st.knee_q] = q[..., 3] - q[..., 2]
        out[..., sw.hip_q] = q[..., 4]
        out[..., sw.knee_q] = q[..., 5] - q[..., 4]
        return out

    def _map_from_mj(self, x: np.ndarray, stance: str) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        st, sw = self.ids[stance], self.ids[other_leg(stance)]
        out = np.empty(x.shape[:-1] + (6,))
        out[..., 0] = x[..., self.rootx_q]
        out[..., 1] = x[..., self.rootz_q]
        out[..., 2] = x[..., st.hip_q]
        out[..., 3] = x[..., st.hip_q] + x[..., st.knee_q] + x[..., st.ankle_q]
        out[..., 4] = x[..., sw.hip_q]
        out[..., 5] = x[..., sw.hip_q] + x[..., sw.knee_q] + x[..., sw.ankle_q]
        return out

    # ---------------------------------------------------------------- readouts
    def foot_angle(self, qpos: np.ndarray, leg: str) -> float:
        """Foot (= shank, ankle locked) angle from the vertical, rad."""
        i = self.ids[leg]
        return float(qpos[i.hip_q] + qpos[i.knee_q] + qpos[i.ankle_q])

    def ankle_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """World (x, z) of the ankle, m, from qpos (no mj_kinematics)."""
        i = self.ids[leg]
        th = float(qpos[i.hip_q])
        sh = th + float(qpos[i.knee_q])
        x = float(qpos[self.rootx_q]) + self._Lt * math.sin(th) + self._Ls * math.sin(sh)
        z = float(qpos[self.rootz_q]) - self._Lt * math.cos(th) - self._Ls * math.cos(sh)
        return x, z

    def foot_point_xz(self, qpos: np.ndarray, leg: str, fwd: float, up: float) -> tuple[float, float]:
        """World (x, z) of the foot-frame point (fwd, up) (m, relative to the ankle)."""
        ax, az = self.ankle_xz(qpos, leg)
        phi = self.foot_angle(qpos, leg)
        c, s = math.cos(phi), math.sin(phi)
        return ax + fwd * c - up * s, az + fwd * s + up * c

    def arc_centre_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """World (x, z) of the foot arc's centre, m."""
        return self.foot_point_xz(qpos, leg, self._Cx, self._Cy)

    def arc_lowest_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """World (x, z) of the lowest point of the full arc circle, m (the rolling contact)."""
        cx, cz = self.arc_centre_xz(qpos, leg)
        return cx, cz - self._R

    def toe_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """World (x, z) of the toe point (end of the arc), m."""
        return self.foot_point_xz(qpos, leg, self.toe_fwd, self.toe_up)

    def heel_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """World (x, z) of the heel end of the arc, m."""
        return self.foot_point_xz(qpos, leg, self.heel_fwd, self.heel_up)

    def contact_point_xz(self, qpos: np.ndarray, leg: str) -> tuple[float, float]:
        """Where the leg's sole touches (or would touch) the floor, m: its lowest point
        (:func:`mjgait.walker.sole.sole_lowest_world`)."""
        ax, az = self.ankle_xz(qpos, leg)
        x, z, _ = sole_lowest_world(ax, az, self.foot_angle(qpos, leg), *self.sole)
        return x, z

    def kinetic_energy(self, data: mujoco.MjData, qvel: np.ndarray | None = None) -> float:
        """0.5 qvel' M qvel, J, with M at ``data.qpos`` (needs mj_forward/mj_crb done)."""
        v = data.qvel if qvel is None else qvel
        Mv = np.zeros(self.model.nv)
        mujoco.mj_mulM(self.model, data, Mv, np.asarray(v, dtype=float))
        return 0.5 * float(np.dot(v, Mv))

    def _potential(self, data: mujoco.MjData) -> float:
        m = self.model
        g = -float(m.opt.gravity[2])
        pe = g * float(np.dot(m.body_mass, data.xipos[:, 2]))
        d = float(data.qpos[self.ids["right"].hip_q] - data.qpos[self.ids["left"].hip_q])
        pe += 0.5 * float(np.ravel(m.tendon_stiffness[self.hip_spring])[0]) * d * d
        return pe

    def total_energy(self, data: mujoco.MjData) -> float:
        """Kinetic + potential energy, J, of ``data`` (kinematics and mass matrix must be fresh)."""
        return self.kinetic_energy(data) + self._potential(data)

    def leg_kinetic_energy(self, data: mujoco.MjData, leg: str, qvel: np.ndarray | None = None) -> float:
        """Kinetic energy of one leg's bodies (thigh, shank, foot), J, at ``data``'s
        configuration (kinematics must be fresh) and velocity ``qvel`` (8,)."""
        m = self.model
        v = np.asarray(data.qvel if qvel is None else qvel, dtype=float)
        jp = np.zeros((3, m.nv))
        jr = np.zeros((3, m.nv))
        ke = 0.0
        for b in self.body_ids_of_leg[leg]:
            mujoco.mj_jacBodyCom(m, data, jp, jr, b)
            vc = jp @ v
            w = jr @ v
            # body_inertia is about the body's principal axes at the CoM; planar motion
            # turns about y only
            ke += 0.5 * float(m.body_mass[b]) * float(vc @ vc)
            ke += 0.5 * float(m.body_inertia[b, 1]) * float(w[1] ** 2)
        return ke

@functools.lru_cache(maxsize=32)
def walker_model(params: WalkerParams, timestep_s: float | None = None, contacts: str = "default") -> WalkerModel:
    """A cached :class:`WalkerModel` per parameter set and timestep (compile once, reuse).

    The controller edits a few fields of its model while it runs and sets them back
    at every step start; use one controller per model at a time."""
    return WalkerModel(params, timestep_s=timestep_s, contacts=contacts)

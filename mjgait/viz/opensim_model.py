"""The walker as an OpenSim model (``.osim``), written with the standard library only.

:func:`write_osim` writes an OpenSim 4.x model document (``Version="40000"``) built
from a :class:`~mjgait.walker.params.WalkerParams`, so that the ``.mot`` of
:mod:`mjgait.viz.export` plays on it in the OpenSim GUI or drives it from the
``opensim`` Python package. Nothing here imports ``opensim``.

Frames and conventions (OpenSim's: X forward, Y up, Z out of the plane, a rotation
about +Z counter-clockwise seen from +Z; the walker's own conventions are those of
:mod:`mjgait.walker.params`):

* ``pelvis``: the upper body, a point mass (zero inertia) at the hip. Its joint
  ``ground_pelvis`` (a ``CustomJoint``) only translates: ``pelvis_tx`` along X and
  ``pelvis_ty`` along Y, the hip height above the floor (the floor is Y = 0). The
  trunk stays upright, as in the walker.
* ``thigh_r``/``thigh_l``: origin at the hip, the segment along its body's -Y. The
  ``PinJoint`` ``hip_r``/``hip_l`` about Z has coordinate ``hip_flexion_r``/``_l`` =
  the thigh angle from the vertical (+ knee ahead of the hip is counter-clockwise
  about +Z when the walker walks towards +X).
* ``shank_r``/``shank_l``: origin at the knee, the segment along -Y. The knee
  (``CustomJoint`` ``knee_r``/``knee_l``) turns the shank about -Z by
  ``knee_angle_r``/``_l`` = knee flexion = thigh - shank, so positive is flexed, as
  exported (the Rajagopal model's sign).
* ``foot_r``/``foot_l``: origin at the ankle, welded to the shank (the walker's ankle
  is locked at 0): its X is forward and Y up when the shank is vertical, like the
  foot frame of :mod:`mjgait.walker.params`.

Mass properties are Table A1's: each segment's mass, its CoM (thigh and shank on the
segment axis, foot ahead of and below the ankle) and its inertia about Z through the
CoM. The model is planar, so the out-of-plane inertias only have to make a valid
(positive, triangle-inequality) inertia: the second transverse axis (X for thigh and
shank, Y for the foot) gets the in-plane value, as for a slender rod, and the long
axis 1 % of it (at least 1e-6 kg m^2).

The sole's arc (radius R about the arc centre, heel end to toe end) is drawn with
``ContactSphere`` elements on each foot: ``N_SOLE_SPHERES`` spheres of radius
``SOLE_SPHERE_RADIUS_M`` at evenly spaced arc angles, each touching the arc from the
inside (its centre at R - r from the arc centre), so the lowest point of the sphere
set is the walker's sole to within the sag between neighbours. A ``ContactHalfSpace``
is the floor at Y = 0. Thighs and shanks are drawn as
3 cm cylinders (display only). The model holds no forces: a ``HuntCrossleyForce`` between
these geometries would make a contact model, but the walker's rolling feet are
kinematic constraints, not contact forces, so none is added.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from mjgait.infra.outputs import atomic_path
from mjgait.walker.params import WalkerParams

__all__ = ["osim_tree", "write_osim", "COORDINATES", "BODIES", "OSIM_VERSION",
           "N_SOLE_SPHERES", "SOLE_SPHERE_RADIUS_M"]

#: the document version written: OpenSim 4.0's format, read by every OpenSim 4.x
OSIM_VERSION = "40000"
#: the coordinates, in the order and with the names of the ``.mot`` columns of mjgait.viz.export
COORDINATES = ("pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r", "hip_flexion_l", "knee_angle_l")
BODIES = ("pelvis", "thigh_r", "shank_r", "foot_r", "thigh_l", "shank_l", "foot_l")
N_SOLE_SPHERES = 9
SOLE_SPHERE_RADIUS_M = 0.01
_SEGMENT_RADIUS_M = 0.03  # drawn cylinders only


def _num(x: float) -> str:
    return repr(float(x)) if x != 0 else "0"


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    el = ET.SubElement(parent, tag, attrib)
    if text is not None:
        el.text = text
    return el


def _inertia(i_z: float, long_axis: str) -> tuple[float, float, float]:
    """(Ixx, Iyy, Izz) of a planar segment: Izz given, the other transverse axis the same, the long axis 1 %."""
    small = max(0.01 * i_z, 1e-6)
    return (small, i_z, i_z) if long_axis == "x" else (i_z, small, i_z)


def _offset_frame(parent: ET.Element, name: str, socket_parent: str, translation=(0.0, 0.0, 0.0),
                  orientation=(0.0, 0.0, 0.0)) -> ET.Element:
    f = _sub(parent, "PhysicalOffsetFrame", name=name)
    _sub(f, "socket_parent", socket_parent)
    _sub(f, "translation", _vec(*translation))
    _sub(f, "orientation", _vec(*orientation))
    return f


def _body(bodies: ET.Element, name: str, mass: float, com: tuple[float, float], inertia: tuple[float, float, float],
          segment_length: float = 0.0) -> None:
    b = _sub(bodies, "Body", name=name)
    _sub(b, "mass", _num(mass))
    _sub(b, "mass_center", _vec(com[0], com[1], 0.0))
    _sub(b, "inertia", _vec(*inertia, 0.0, 0.0, 0.0))
    if segment_length > 0:  # a cylinder along the segment, for the GUI only
        comps = _sub(b, "components")
        f = _offset_frame(comps, f"{name}_geometry_frame", "..", (0.0, -segment_length / 2, 0.0))
        geo = _sub(f, "attached_geometry")
        cyl = _sub(geo, "Cylinder", name=f"{name}_segment")
        _sub(cyl, "socket_frame", "..")
        _sub(cyl, "radius", _num(_SEGMENT_RADIUS_M))
        _sub(cyl, "half_height", _num(segment_length / 2))


def _coordinate(coords: ET.Element, name: str, rng: tuple[float, float], default: float = 0.0) -> None:
    c = _sub(coords, "Coordinate", name=name)
    _sub(c, "default_value", _num(default))
    _sub(c, "range", _vec(*rng))
    _sub(c, "clamped", "false")
    _sub(c, "locked", "false")


def _joint(joints: ET.Element, kind: str, name: str, parent: str, child: str) -> ET.Element:
    """A joint element whose sockets name its two offset frames (see :func:`_joint_frames`)."""
    j = _sub(joints, kind, name=name)
    _sub(j, "socket_parent_frame", f"{parent}_offset")
    _sub(j, "socket_child_frame", f"{child}_offset")
    return j


def _joint_frames(j: ET.Element, parent: str, child: str, parent_at=(0.0, 0.0, 0.0)) -> None:
    """The joint's frames: ``<parent>_offset`` at ``parent_at`` in the parent, ``<child>_offset`` at the child."""
    frames = _sub(j, "frames")
    _offset_frame(frames, f"{parent}_offset", "/ground" if parent == "ground" else f"/bodyset/{parent}", parent_at)
    _offset_frame(frames, f"{child}_offset", f"/bodyset/{child}")


def _spatial_transform(j: ET.Element, axes: dict[str, tuple[str, tuple[float, float, float]]]) -> None:
    """A CustomJoint's six TransformAxis.

    ``axes`` maps an axis name (``rotation1`` ...) to (coordinate, direction); a coordinate of ``""``
    leaves that axis unused (it turns by 0) but sets its direction, which must stay independent of
    the other rotation axes. Axes not named are unused, along X, Y, Z in turn.
    """
    st = _sub(j, "SpatialTransform")
    unit = {"1": (1.0, 0.0, 0.0), "2": (0.0, 1.0, 0.0), "3": (0.0, 0.0, 1.0)}
    for kind in ("rotation", "translation"):
        for k in "123":
            ax = f"{kind}{k}"
            coord, direction = axes.get(ax, ("", unit[k]))
            ta = _sub(st, "TransformAxis", name=ax)
            _sub(ta, "coordinates", coord)
            _sub(ta, "axis", _vec(*direction))
            if coord:  # the coordinate itself (identity function): the axis turns or moves by its value
                _sub(_sub(ta, "LinearFunction", name="function"), "coefficients", "1 0")


def osim_tree(p: WalkerParams | None = None, name: str = "mjgait_walker") -> ET.ElementTree:
    """The OpenSim model document of the walker ``p`` (default: nominal parameters)."""
    p = p or WalkerParams()
    doc = ET.Element("OpenSimDocument", Version=OSIM_VERSION)
    model = _sub(doc, "Model", name=name)
    _sub(model, "credits", "mjgait: planar passive-knee walker (van der Krogt et al. 2010, Table A1)")
    _sub(model, "publications", "M. M. van der Krogt et al., How Crouch Gait Can Dynamically Induce Stiff-Knee "
                                "Gait, Ann. Biomed. Eng. 38(4):1593-1606, 2010, doi:10.1007/s10439-010-9952-2")
    _sub(model, "length_units", "meters")
    _sub(model, "force_units", "N")
    _sub(model, "gravity", _vec(0.0, -p.gravity_m_s2, 0.0))
    _sub(model, "Ground", name="ground")

    lt, ls = p.thigh_length_m, p.shank_length_m
    bodies = _sub(_sub(model, "BodySet", name="bodyset"), "objects")
    _body(bodies, "pelvis", p.upper_body_mass_kg, (0.0, 0.0), (0.0, 0.0, 0.0))
    for side in "rl":
        _body(bodies, f"thigh_{side}", p.thigh_mass_kg, (0.0, -p.thigh_com_m), _inertia(p.thigh_inertia_kgm2, "y"), lt)
        _body(bodies, f"shank_{side}", p.shank_mass_kg, (0.0, -p.shank_com_m), _inertia(p.shank_inertia_kgm2, "y"), ls)
        _body(bodies, f"foot_{side}", p.foot_mass_kg, (p.foot_com_forward_m, -p.foot_com_down_m),
              _inertia(p.foot_inertia_kgm2, "x"))

    joints = _sub(_sub(model, "JointSet", name="jointset"), "objects")
    j = _joint(joints, "CustomJoint", "ground_pelvis", "ground", "pelvis")
    coords = _sub(j, "coordinates")
    _coordinate(coords, "pelvis_tx", (-50.0, 50.0))
    _coordinate(coords, "pelvis_ty", (-1.0, 3.0), default=p.leg_length_m)
    _joint_frames(j, "ground", "pelvis")
    _spatial_transform(j, {"translation1": ("pelvis_tx", (1.0, 0.0, 0.0)),
                           "translation2": ("pelvis_ty", (0.0, 1.0, 0.0))})
    half_pi = math.pi / 2
    for side in "rl":
        j = _joint(joints, "PinJoint", f"hip_{side}", "pelvis", f"thigh_{side}")
        _coordinate(_sub(j, "coordinates"), f"hip_flexion_{side}", (-half_pi, half_pi))
        _joint_frames(j, "pelvis", f"thigh_{side}")
        j = _joint(joints, "CustomJoint", f"knee_{side}", f"thigh_{side}", f"shank_{side}")
        _coordinate(_sub(j, "coordinates"), f"knee_angle_{side}", (-0.2, 2.5))
        _joint_frames(j, f"thigh_{side}", f"shank_{side}", (0.0, -lt, 0.0))
        # flexion turns the shank clockwise about +Z (its distal end backwards): axis -Z; the
        # unused rotation axes X and Y keep the three independent
        _spatial_transform(j, {"rotation1": (f"knee_angle_{side}", (0.0, 0.0, -1.0)),
                               "rotation2": ("", (1.0, 0.0, 0.0)), "rotation3": ("", (0.0, 1.0, 0.0))})
        j = _joint(joints, "WeldJoint", f"ankle_{side}", f"shank_{side}", f"foot_{side}")
        _joint_frames(j, f"shank_{side}", f"foot_{side}", (0.0, -ls, 0.0))

    contacts = _sub(_sub(model, "ContactGeometrySet", name="contactgeometryset"), "objects")
    floor = _sub(contacts, "ContactHalfSpace", name="floor")
    _sub(floor, "socket_frame", "/ground")
    _sub(floor, "location", _vec(0.0, 0.0, 0.0))
    _sub(floor, "orientation", _vec(0.0, 0.0, -half_pi))  # the half space's normal (-X) turned to +Y
    r = SOLE_SPHERE_RADIUS_M
    rr = p.foot_radius_m - r
    a0, a1 = p.heel_arc_angle_rad, p.toe_arc_angle_rad
    for side in "rl":
        for i in range(N_SOLE_SPHERES):
            al = a0 + (a1 - a0) * i / (N_SOLE_SPHERES - 1)
            s = _sub(contacts, "ContactSphere", name=f"sole_{side}_{i}")
            _sub(s, "socket_frame", f"/bodyset/foot_{side}")
            _sub(s, "location", _vec(p.foot_centre_forward_m + rr * math.sin(al),
                                     p.foot_centre_up_m - rr * math.cos(al), 0.0))
            _sub(s, "orientation", _vec(0.0, 0.0, 0.0))
            _sub(s, "radius", _num(r))
    tree = ET.ElementTree(doc)
    ET.indent(tree, space="\t")
    return tree


def write_osim(p: WalkerParams | None, path: str | os.PathLike, name: str | None = None) -> Path:
    """Write :func:`osim_tree` of ``p`` to ``path`` (suffix ``.osim``); the model is named after the file."""
    path = Path(path)
    if path.suffix.lower() != ".osim":
        raise ValueError(f"OpenSim model file must end in .osim, got {path.name!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        osim_tree(p, name or path.stem).write(tmp, encoding="UTF-8", xml_declaration=True)
    return path

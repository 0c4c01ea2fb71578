"""MuJoCo off-screen frames of the walker: the display model, scene decorations, the GL probe.

MuJoCo picks its GL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported;
:mod:`mjgait.viz.render` sets ``MUJOCO_GL=egl`` if it is unset before anything imports mujoco.
"""

from __future__ import annotations

import atexit
import functools
import math
import os
import threading

import numpy as np

from mjgait.viz.playback import (
    FLOOR_LABEL_M,
    FLOOR_TICK_M,
    GHOST_OUTLINE_R,
    GHOST_OUTLINE_RGBA,
    GHOST_OUTLINE_Y,
    GHOST_RGBA,
    STANCE_RGBA,
    SWING_RGBA,
    floor_label,
)
from mjgait.walker.geometry import segment_points


class GLUnavailableError(RuntimeError):
    """No OpenGL context could be made for MuJoCo's off-screen renderer."""


# --- MuJoCo renderer ----------------------------------------------------------------------


def _gl_fix_message(err: BaseException) -> str:
    backend = os.environ.get("MUJOCO_GL", "")
    return (
        f"could not create an OpenGL context for MuJoCo's off-screen renderer "
        f"(MUJOCO_GL={backend or 'unset'}; {type(err).__name__}: {err}). Fix: install the GL "
        "libraries (Debian/Ubuntu: apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri; "
        "or libosmesa6 for MUJOCO_GL=osmesa), set MUJOCO_GL=egl (head-less) or MUJOCO_GL=osmesa "
        "before Python starts, or draw without GL: --renderer stick / frames(..., renderer='stick')."
    )


THIGH_R, SHANK_R, SOLE_R, HIP_R = 0.04, 0.03, 0.012, 0.06  # visual radii, m (as walker.xml)


_EYE3 = np.eye(3).ravel()


def _scn_add(scn, gtype: int, size, pos, rgba, mat=None):
    """Append one decor geom to an MjvScene (None when the scene is full)."""
    import mujoco

    if scn.ngeom >= scn.maxgeom:
        return None
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, gtype, np.asarray(size, float), np.asarray(pos, float),
                        _EYE3 if mat is None else np.asarray(mat, float), np.asarray(rgba, np.float32))
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scn.ngeom += 1
    return g


def _scn_capsule(scn, a2: np.ndarray, b2: np.ndarray, radius: float, rgba, y: float = 0.0) -> None:
    """A capsule between the 2-D (x, height) points a2 and b2, in the plane at depth y."""
    import mujoco

    g = _scn_add(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, (radius, 0, 0), (0, 0, 0), rgba)
    if g is not None:
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, radius,
                             np.array([a2[0], y, a2[1]]), np.array([b2[0], y, b2[1]]))


def _scn_sole(scn, pts: dict, role: str, rgba, y: float) -> None:
    """The foot outline, ankle -> sole (heel to toe) -> ankle, as a chain of thin capsules."""
    sole = pts[f"sole_{role}"][::3]
    chain = np.vstack([pts[f"ankle_{role}"][None], sole, pts[f"ankle_{role}"][None]])
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        _scn_capsule(scn, a, b, SOLE_R, rgba, y)


def _scn_line_in_front(scn, chain: list, y_from: float, y_to: float, eye: np.ndarray, radius: float,
                       rgba) -> None:
    """The 2-D (x, height) polyline ``chain``, which lies at depth ``y_from``, drawn as thin capsules
    at the depth ``y_to`` nearer the camera at ``eye``, where it is seen: each point slides along
    its line of sight, so the line lands on the chain's true place in the image and shows over
    whatever is in front of the chain (the radius shrinks in proportion)."""
    s = (y_to - eye[1]) / (y_from - eye[1])

    def near(p2):
        x = eye + (np.array([p2[0], y_from, p2[1]]) - eye) * s
        return np.array([x[0], x[2]]), float(x[1])

    for a, b in zip(chain[:-1], chain[1:], strict=True):
        (a2, y), (b2, _) = near(a), near(b)
        _scn_capsule(scn, a2, b2, radius * s, rgba, y)


def _scn_ghost_outline(scn, gp: dict, eye: np.ndarray) -> None:
    """The ghost's legs as thin lines drawn in front of the walker (depth GHOST_OUTLINE_Y), where the
    ghost at the walker's own plane (y = 0) would be seen from ``eye`` (the camera position), so the
    outline stays visible when the ghost coincides with the walker."""
    for role in ("sw", "st"):
        chain = [gp["hip"], gp[f"knee_{role}"], gp[f"ankle_{role}"]] + list(gp[f"sole_{role}"][::4])
        chain.append(gp[f"ankle_{role}"])
        _scn_line_in_front(scn, chain, 0.0, GHOST_OUTLINE_Y, eye, GHOST_OUTLINE_R, GHOST_OUTLINE_RGBA)


#: the far leg's centre line, drawn over the near leg where the legs cross: radius (m) and depth
#: (m, in front of the near leg's capsules at LEG_Y[0] - THIGH_R); its colour is the far leg's own,
#: darkened by FAR_LINE_SHADE, so on the far leg itself it reads as a stripe down its middle
FAR_LINE_R, FAR_LINE_Y, FAR_LINE_SHADE = 0.008, -0.16, 0.65


def _scn_far_leg_line(scn, pts: dict, role: str, y_leg: float, eye: np.ndarray) -> None:
    """The far leg (role ``role``, drawn at depth ``y_leg``) as a line in front of the near leg."""
    rgba = tuple(FAR_LINE_SHADE * c for c in (STANCE_RGBA if role == "st" else SWING_RGBA)[:3]) + (1.0,)
    chain = [pts["hip"], pts[f"knee_{role}"], pts[f"ankle_{role}"]]
    _scn_line_in_front(scn, chain, y_leg, FAR_LINE_Y, eye, FAR_LINE_R, rgba)


def _scn_decorate(scn, q: np.ndarray, params, ghost_q: np.ndarray | None, ghost_params, *,
                  y_st: float = 0.0, y_sw: float = 0.0, eye: np.ndarray | None = None,
                  pts: dict | None = None, ghost_pts: dict | None = None) -> None:
    """Add the soles, the stance marker, the floor markers, a backdrop and the ghost to ``scn``.

    ``y_st``, ``y_sw``: depth (m, + away from the camera) at which the stance and swing
    legs are drawn. ``pts``, ``ghost_pts``: ``segment_points`` of ``q`` and ``ghost_q`` when
    the caller has them already (a video computes them for all its frames in one call).
    """
    import mujoco

    G = mujoco.mjtGeom
    # the sole of each leg in its role colour, at its leg's depth
    pts = segment_points(q, params) if pts is None else pts
    _scn_sole(scn, pts, "st", STANCE_RGBA, y_st)
    _scn_sole(scn, pts, "sw", SWING_RGBA, y_sw)
    # stance marker: a flat disc of the stance colour on the floor under the contact point
    sole = pts["sole_st"]
    c = sole[int(np.argmin(sole[:, 1]))]
    _scn_add(scn, G.mjGEOM_CYLINDER, (0.08, 0.0015, 0), (c[0], y_st, 0.0015), STANCE_RGBA[:3] + (0.9,))
    # backdrop: the scene has no skybox, so a pale wall far behind the walker
    _scn_add(scn, G.mjGEOM_BOX, (40.0, 0.01, 10.0), (q[0], 8.0, 0.0), (0.80, 0.86, 0.92, 1.0))
    # distance markers across the walkway: thin every FLOOR_TICK_M, thick every FLOOR_LABEL_M (the
    # ones :func:`_label_floor` writes the distance under)
    for xm in np.arange(math.floor(q[0] - 3), math.ceil(q[0] + 3) + 1e-9, FLOOR_TICK_M):
        major = abs(xm / FLOOR_LABEL_M - round(xm / FLOOR_LABEL_M)) < 1e-9
        _scn_add(scn, G.mjGEOM_BOX, (0.01 if major else 0.004, 0.3, 0.0008), (xm, 0.0, 0.0008),
                 (0.1, 0.1, 0.1, 1.0) if major else (0.35, 0.35, 0.35, 1.0))
    if ghost_q is not None:
        gp = segment_points(ghost_q, ghost_params) if ghost_pts is None else ghost_pts
        y = 0.25  # behind the walker (seen from the camera), so it never hides it
        for role in ("sw", "st"):
            _scn_capsule(scn, gp["hip"], gp[f"knee_{role}"], THIGH_R, GHOST_RGBA, y)
            _scn_capsule(scn, gp[f"knee_{role}"], gp[f"ankle_{role}"], SHANK_R, GHOST_RGBA, y)
            _scn_sole(scn, gp, role, GHOST_RGBA, y)
        _scn_add(scn, G.mjGEOM_SPHERE, (HIP_R, 0, 0), (gp["hip"][0], y, gp["hip"][1]), GHOST_RGBA)
        if eye is not None:
            _scn_ghost_outline(scn, gp, np.asarray(eye, float))


def project(cam, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Pixel coordinates (n, 2: column, row) of world ``points`` (n, 3) in a frame of ``size`` (W, H)
    seen by the perspective ``mjvGLCamera`` ``cam`` (a frustum width of 0: from the aspect ratio)."""
    W, H = size
    pos, fwd, up = (np.asarray(getattr(cam, k), float) for k in ("pos", "forward", "up"))
    right = np.cross(fwd, up)
    d = np.atleast_2d(points) - pos
    z = d @ fwd
    near, top, bottom = cam.frustum_near, cam.frustum_top, cam.frustum_bottom
    half_w = cam.frustum_width if cam.frustum_width > 0 else 0.5 * (top - bottom) * W / H
    left = cam.frustum_center - half_w
    u = ((d @ right) * near / z - left) / (2 * half_w) * W
    v = (top - (d @ up) * near / z) / (top - bottom) * H
    return np.stack([u, v], axis=1)


#: the floor's distance labels: depth (m) of the point they hang under (the near end of the
#: markers, which span y = -0.3 .. 0.3) and their colour
FLOOR_LABEL_Y, FLOOR_LABEL_RGB = -0.3, (25, 25, 25)


@functools.lru_cache(maxsize=64)
def _text_mask(text: str, px: int) -> np.ndarray:
    """Coverage (h, w) float32 in 0-1 of ``text`` drawn at ``px`` pixels (anti-aliased), made once."""
    from PIL import Image, ImageDraw

    from mjgait.viz.playback import _font

    font = _font(px)
    w = int(np.ceil(ImageDraw.Draw(Image.new("L", (1, 1))).textlength(text, font=font))) + 2
    im = Image.new("L", (w, px + 4), 0)
    ImageDraw.Draw(im).text((1, 0), text, fill=255, font=font)
    return np.asarray(im, dtype=np.float32) / 255.0


def _label_floor(img: np.ndarray, cam, x_hip: float) -> None:
    """Write the distance under each thick floor marker in view (``0 m``, ``0.5 m``, ...), in place:
    MuJoCo's own geom labels are white, unreadable on the pale checker. Each label's anti-aliased
    coverage is drawn once (:func:`_text_mask`) and blended into the frame where the marker's near
    end is seen: a third of the cost of drawing the text with PIL on every frame."""
    H, W = img.shape[:2]
    xs = np.arange(math.floor((x_hip - 3) / FLOOR_LABEL_M), math.ceil((x_hip + 3) / FLOOR_LABEL_M) + 1) * FLOOR_LABEL_M
    uv = project(cam, np.column_stack([xs, np.full_like(xs, FLOOR_LABEL_Y), np.zeros_like(xs)]), (W, H))
    px = max(7, H // 30)
    rgb = np.array(FLOOR_LABEL_RGB, np.float32)
    for x, (u, v) in zip(xs, uv, strict=True):
        a = _text_mask(floor_label(x), px)
        h, w = a.shape
        r0, c0 = int(v) + 2, int(round(u - w / 2))
        if r0 < 0 or r0 + h > H or c0 < 0 or c0 + w > W:
            continue
        band = img[r0:r0 + h, c0:c0 + w].astype(np.float32)
        img[r0:r0 + h, c0:c0 + w] = (band + (rgb - band) * a[..., None] + 0.5).astype(np.uint8)


class _WalkerView:
    """The walker model prepared for display: its own compiled copy of
    :class:`mjgait.engines.mujoco.model.WalkerModel` (so these visual tweaks never touch the model
    the physics uses), posed through ``coords_to_qpos``, legs coloured by role.

    The contact arc is a capsule of radius R (0.3 m) that would draw as a large disc, so
    it (and the 1 mm toe sphere) is hidden in geom group 3 and the sole is drawn instead
    by :func:`_scn_decorate`.
    """

    def __init__(self, params, offscreen_size: tuple[int, int] | None = None) -> None:
        import mujoco

        from mjgait.engines.mujoco.model import LEGS, WalkerModel

        self.params = params
        self.walker = WalkerModel(params)
        m = self.model = self.walker.model
        if offscreen_size is not None:
            m.vis.global_.offwidth = max(offscreen_size[0], int(m.vis.global_.offwidth))
            m.vis.global_.offheight = max(offscreen_size[1], int(m.vis.global_.offheight))
        self.legs = LEGS  # physical leg 0, 1 -> MuJoCo leg name
        self.geom_leg = np.full(m.ngeom, -1)
        for k, leg in enumerate(LEGS):
            ids = self.walker.ids[leg]
            for g in (ids.arc, ids.toe):
                m.geom_group[g] = 3
            self.geom_leg[np.isin(m.geom_bodyid, (ids.thigh, ids.shank, ids.foot))] = k
        m.geom_rgba[m.geom_bodyid == self.walker.pelvis] = (0.25, 0.25, 0.25, 1.0)
        self.data = mujoco.MjData(m)

    def pose(self, q: np.ndarray, stance_leg: int, *, recolor_model: bool = False) -> None:
        import mujoco

        self.data.qpos[:] = self.walker.coords_to_qpos(q, self.legs[stance_leg])
        mujoco.mj_forward(self.model, self.data)
        if recolor_model:  # the interactive viewer rebuilds its scene from the model
            for k in (0, 1):
                self.model.geom_rgba[self.geom_leg == k] = STANCE_RGBA if k == stance_leg else SWING_RGBA

    #: depth (m, + away from the camera) of each physical leg's geoms in rendered frames: the
    #: model has both legs in the plane y = 0, where the swing leg hides behind the stance leg
    #: at mid-stance; apart, the walker reads as two legs side by side (near leg 0, far leg 1)
    LEG_Y = (-0.07, 0.07)

    def recolor_scene(self, scn, stance_leg: int, *, separate_legs: bool = False) -> None:
        import mujoco

        for i in range(scn.ngeom):
            g = scn.geoms[i]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and 0 <= g.objid < len(self.geom_leg):
                leg = self.geom_leg[g.objid]
                if leg >= 0:
                    g.rgba[:] = STANCE_RGBA if leg == stance_leg else SWING_RGBA
                    if separate_legs:
                        g.pos[1] += self.LEG_Y[leg]


def _side_camera(cam) -> None:
    """Side view from -y (walking direction +x to the right), hip near the frame centre."""
    import mujoco

    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth = 90.0
    cam.elevation = -5.0
    cam.distance = 2.3


#: off-screen render qualities (:class:`_MujocoRenderer`). ``"fast"``: no multisampling,
#: spheres and capsules of 16 slices by 8 stacks instead of the model's 28 by 16 (the same look
#: at video sizes); on Mesa's software renderer (llvmpipe, 640x480) 4x multisampling more than
#: doubled the time of a frame, and the finer tessellation took 7.0 against 4.6 ms once the
#: floor was drawn as a box. ``"high"``: the model's tessellation with 4x multisampling
#: (smooth edges on the thin soles and floor markers). Neither draws shadows: they cost about
#: 60 % of a frame there, and the sun's shadow map, spread over the whole floor, is blocky.
QUALITIES = ("fast", "high")
_QUALITY = {"fast": {"offsamples": 0, "numslices": 16, "numstacks": 8, "shadowsize": 0, "shadow": False},
            "high": {"offsamples": 4, "shadowsize": 0, "shadow": False}}
#: scene capacity: the model's geoms and the decorations (soles, markers, ghost) are < 300
MAX_SCENE_GEOMS = 1000
#: half extent (m) of the box drawn for the floor plane: wider and deeper than the view,
#: the backdrop of :func:`_scn_decorate` at y = 8 m hides its far edge
FLOOR_HALF_X, FLOOR_HALF_Y, FLOOR_HALF_Z = 40.0, 9.0, 0.0005


def check_quality(quality: str) -> str:
    if quality not in QUALITIES:
        raise ValueError(f"quality must be one of {QUALITIES}, got {quality!r}")
    return quality


def _infinite_planes(model) -> frozenset[int]:
    import mujoco

    return frozenset(int(i) for i in np.nonzero((model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)
                                                & (model.geom_size[:, 0] <= 0))[0])


def _floor_as_box(scn, model, data, x: float, planes: frozenset[int] | None = None) -> None:
    """Draw the infinite floor plane(s) in ``scn`` as a thin box under the walker, top face at
    the plane, same material: MuJoCo draws an infinite plane as a fine grid of quads out to the
    far clip distance, which cost Mesa's software renderer about 5 of the 15 ms of a 640x480
    frame, while a box is a few dozen triangles. The box follows the walker by whole periods of
    the floor's texture, so the checker stays fixed on the ground: with ``texuniform`` MuJoCo
    maps one texture image onto ``2 / texrepeat`` m of a plane or a box face. A plane with a
    texture stretched over its size (no ``texuniform``) is left as it is. ``planes``: the model's
    infinite planes (:func:`_infinite_planes`), to stop looking once they are all found."""
    import mujoco

    left = set(_infinite_planes(model) if planes is None else planes)
    for i in range(scn.ngeom):
        if not left:
            break
        g = scn.geoms[i]
        if g.objtype != mujoco.mjtObj.mjOBJ_GEOM or g.objid not in left or g.type != mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        left.discard(g.objid)
        mat = int(model.geom_matid[g.objid])
        periods = (1.0, 1.0)
        if mat >= 0 and (np.asarray(model.mat_texid[mat]) >= 0).any():
            if not model.mat_texuniform[mat] or (model.mat_texrepeat[mat] <= 0).any():
                continue
            periods = tuple(2.0 / float(r) for r in model.mat_texrepeat[mat])
        # half extents in whole periods: the checker lines up whether the box's texture
        # coordinates start at its centre or at its corner
        hx, hy = (math.ceil(h / T) * T for h, T in zip((FLOOR_HALF_X, FLOOR_HALF_Y), periods, strict=True))
        # the scene has the plane where MuJoCo centres its drawing (it follows the camera):
        # start from the geom's own place
        rot = data.geom_xmat[g.objid].reshape(3, 3)
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size[:] = (hx, hy, FLOOR_HALF_Z)
        g.pos[:] = data.geom_xpos[g.objid] + rot[:, 0] * (round(x / periods[0]) * periods[0]) - FLOOR_HALF_Z * rot[:, 2]
        g.mat[:] = rot


class _MujocoRenderer:
    """Off-screen MuJoCo rendering of the walker model, with an optional ghost and markers.

    :meth:`render` returns one buffer reused by every frame: copy it to keep it.
    ``floor_as_box=False`` draws the floor as MuJoCo's infinite plane (:func:`_floor_as_box`).
    """

    def __init__(self, params, size: tuple[int, int], ghost_params=None, quality: str = "fast", *,
                 floor_as_box: bool = True) -> None:
        try:
            import mujoco
        except Exception as err:  # an invalid MUJOCO_GL makes the import itself fail
            raise GLUnavailableError(_gl_fix_message(err)) from err
        W, H = size
        q = _QUALITY[check_quality(quality)]
        self.ghost_params = ghost_params
        self.view = _WalkerView(params, (W, H))
        vq = self.view.model.vis.quality
        for k in ("offsamples", "numslices", "numstacks", "shadowsize"):
            if k in q:
                setattr(vq, k, q[k])
        try:
            self.renderer = mujoco.Renderer(self.view.model, height=H, width=W, max_geom=MAX_SCENE_GEOMS)
        except Exception as err:
            raise GLUnavailableError(_gl_fix_message(err)) from err
        self.cam = mujoco.MjvCamera()
        _side_camera(self.cam)
        self.opt = mujoco.MjvOption()
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(q["shadow"])
        self._buf = np.empty((H, W, 3), np.uint8)
        self._planes = _infinite_planes(self.view.model) if floor_as_box else frozenset()

    def render(self, q: np.ndarray, stance_leg: int, ghost_q: np.ndarray | None, *,
               pts: dict | None = None, ghost_pts: dict | None = None) -> np.ndarray:
        self.view.pose(q, stance_leg)
        self.cam.lookat[:] = (q[0] + 0.1, 0.0, 0.6)
        self.renderer.update_scene(self.view.data, camera=self.cam, scene_option=self.opt)
        scn = self.renderer.scene
        self.view.recolor_scene(scn, stance_leg, separate_legs=True)
        _floor_as_box(scn, self.view.model, self.view.data, float(q[0]), self._planes)
        ly = self.view.LEG_Y
        eye = 0.5 * (np.array(scn.camera[0].pos) + np.array(scn.camera[1].pos))
        pts = segment_points(q, self.view.params) if pts is None else pts
        _scn_decorate(scn, q, self.view.params, ghost_q, self.ghost_params,
                      y_st=ly[stance_leg], y_sw=ly[1 - stance_leg], eye=eye, pts=pts, ghost_pts=ghost_pts)
        # physical leg 1 is the far one (LEG_Y): its centre line shows where the near leg hides it
        _scn_far_leg_line(scn, pts, "st" if stance_leg == 1 else "sw", ly[1], eye)
        out = self.renderer.render(out=self._buf)
        _label_floor(out, scn.camera[0], float(q[0]))
        return out

    def close(self) -> None:
        self.renderer.close()


# --- renderers kept for the next video ------------------------------------------------------

#: idle renderers kept, most recently used last: making one costs about 0.1 s on Mesa's software
#: renderer (the GL context, and in it uploading the floor texture), 10 % of a 2-step video
_POOL: list[tuple[tuple, _MujocoRenderer]] = []
POOL_SIZE = 2
_POOL_LOCK = threading.Lock()
_POOL_ATEXIT = False


def _own_pool() -> None:
    """Forget the entries a forked child inherited: their GL state is the parent's (only the
    parent may close them, and the child has none of their rendering threads)."""
    _POOL[:] = [(k, r) for k, r in _POOL if k[-1] == os.getpid()]


def acquire_renderer(params, size: tuple[int, int], ghost_params=None, quality: str = "fast") -> _MujocoRenderer:
    """A :class:`_MujocoRenderer` for ``params`` at ``size``: an idle one of an earlier video of
    the same walker, size and quality when there is one, else a new one. Hand it back with
    :func:`release_renderer`. Only the main thread keeps renderers: a GL context stays current
    in the thread that used it, where no other thread can use or close it."""
    key = (params, tuple(int(s) for s in size), check_quality(quality), os.getpid())
    main = threading.current_thread() is threading.main_thread()
    with _POOL_LOCK:
        _own_pool()
        for i in range(len(_POOL) - 1, -1, -1):
            if main and _POOL[i][0] == key:
                r = _POOL.pop(i)[1]
                r.ghost_params = ghost_params
                return r
    r = _MujocoRenderer(params, size, ghost_params, quality=quality)
    r.pool_key = key if main else None
    return r


def release_renderer(r: _MujocoRenderer) -> None:
    """Keep ``r`` for the next video (closing the least recently used beyond :data:`POOL_SIZE`),
    or close it when it was not made to be kept (another thread, ``POOL_SIZE`` 0)."""
    global _POOL_ATEXIT

    key = getattr(r, "pool_key", None)
    if key is None or POOL_SIZE <= 0 or threading.current_thread() is not threading.main_thread():
        r.close()
        return
    with _POOL_LOCK:
        _own_pool()
        _POOL.append((key, r))
        evicted = [_POOL.pop(0)[1] for _ in range(max(0, len(_POOL) - POOL_SIZE))]
        if not _POOL_ATEXIT:  # registered after mujoco's EGL clean-up, so it runs before it
            atexit.register(close_renderers)
            _POOL_ATEXIT = True
    for e in evicted:
        e.close()


def close_renderers() -> None:
    """Close the idle renderers kept by :func:`release_renderer` (call it in the main thread)."""
    with _POOL_LOCK:
        _own_pool()
        mine = [r for _, r in _POOL]
        _POOL.clear()
    for r in mine:
        r.close()


def probe_gl() -> str | None:
    """None when MuJoCo can make an off-screen GL context here, else the message naming the fix."""
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco/>")
        mujoco.Renderer(m, height=8, width=8).close()
    except Exception as err:
        return _gl_fix_message(err)
    return None

"""A perspective camera: view and projection matrices, projection to pixels and back.

World conventions (fixed for the whole engine): right-handed, x right, y up, z toward
the viewer; the default camera sits on +z and looks toward -z. Pixel coordinates have
their origin at the top-left corner of the viewport, x right and y down, and pixel
``(i, j)`` covers ``[i, i+1) x [j, j+1)`` (so its centre is ``(i + 0.5, j + 0.5)``).
"""

from __future__ import annotations

import math

import numpy as np


def _normalised(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    if n == 0.0 or not math.isfinite(n):
        raise ValueError(f"cannot normalise vector {v.tolist()}")
    return v / n


class Camera:
    """A perspective camera looking from ``position`` at ``target``.

    Parameters
    ----------
    position, target : array_like of 3 floats
        Eye point and the point it looks at (world units).
    fov_y : float
        Vertical field of view in degrees.
    near, far : float
        Clipping distances along the view direction (``0 < near < far``).
    size : (int, int)
        Viewport size ``(width, height)`` in pixels; sets the aspect ratio and the
        pixel units of :meth:`project` and :meth:`unproject_to_plane`.
    up : array_like of 3 floats
        World direction that appears upward on screen (default +y).
    shift : (float, float)
        Where the optical axis meets the viewport, in normalised device
        coordinates (-1 .. 1, y up); default the centre ``(0, 0)``. An off-centre
        axis (a shifted lens) is how :func:`footage_camera` puts the horizon of
        tilted footage where it was while keeping the camera level.

    Attributes are plain and may be changed at any time (the matrices are computed on
    demand), which is how the camera moves: set ``position`` / ``target``, or use
    :meth:`move`, :meth:`orbit` and :meth:`zoom`.
    """

    def __init__(self, position=(0.0, 0.0, 10.0), target=(0.0, 0.0, 0.0), fov_y: float = 40.0,
                 near: float = 0.1, far: float = 1000.0, size=(1280, 720), up=(0.0, 1.0, 0.0),
                 shift=(0.0, 0.0)):
        self.position = np.asarray(position, dtype=np.float64).copy()
        self.target = np.asarray(target, dtype=np.float64).copy()
        self.up = np.asarray(up, dtype=np.float64).copy()
        self.fov_y = float(fov_y)
        self.near = float(near)
        self.far = float(far)
        self.size = (int(size[0]), int(size[1]))
        self.shift = (float(shift[0]), float(shift[1]))

    # -- frame of the camera ------------------------------------------------------
    @property
    def aspect(self) -> float:
        """Viewport width / height."""
        return self.size[0] / self.size[1]

    @property
    def forward(self) -> np.ndarray:
        """Unit view direction (from the eye toward the target)."""
        return _normalised(self.target - self.position)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit ``(right, up, forward)`` vectors of the camera in world space."""
        f = self.forward
        r = np.cross(f, self.up)
        if np.linalg.norm(r) < 1e-9:  # looking along `up`: straight down onto the floor
            # Put the far side (-z) at the top of the screen, which keeps x to the right.
            r = np.cross(f, np.array([0.0, 0.0, -1.0]) if abs(f[2]) < 0.9 else
                         np.array([0.0, 1.0, 0.0]))
        r = _normalised(r)
        u = np.cross(r, f)
        return r, u, f

    def view_matrix(self) -> np.ndarray:
        """4x4 world-to-view matrix (float64, row-major, for column vectors)."""
        r, u, f = self.basis()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, -f
        m[:3, 3] = -m[:3, :3] @ self.position
        return m

    def projection_matrix(self, aspect: float | None = None) -> np.ndarray:
        """4x4 OpenGL perspective matrix (clip z in [-1, 1])."""
        aspect = self.aspect if aspect is None else float(aspect)
        if not (0.0 < self.near < self.far):
            raise ValueError(f"camera needs 0 < near < far, got near={self.near}, far={self.far}")
        t = 1.0 / math.tan(math.radians(self.fov_y) / 2.0)
        n, f = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0] = t / aspect
        m[1, 1] = t
        # Off-axis (shifted lens): ndc = ndc_centred + shift.
        m[0, 2] = -self.shift[0]
        m[1, 2] = -self.shift[1]
        m[2, 2] = (f + n) / (n - f)
        m[2, 3] = 2.0 * f * n / (n - f)
        m[3, 2] = -1.0
        return m

    def view_depth(self, points) -> np.ndarray:
        """Distance of each point in front of the camera along the view direction."""
        points = np.asarray(points, dtype=np.float64)
        return (points - self.position) @ self.forward

    def pixels_per_unit(self, depth) -> np.ndarray:
        """Screen pixels per world unit for a camera-facing object at view ``depth``."""
        focal = self.size[1] / (2.0 * math.tan(math.radians(self.fov_y) / 2.0))
        return focal / np.asarray(depth, dtype=np.float64)

    # -- projection ---------------------------------------------------------------
    def project(self, points, size=None) -> np.ndarray:
        """Pixel coordinates ``(n, 2)`` of world points ``(n, 3)`` (or one point ``(3,)``).

        Points behind the camera give NaN.
        """
        points = np.asarray(points, dtype=np.float64)
        single = points.ndim == 1
        pts = np.atleast_2d(points)
        w, h = self.size if size is None else size
        homo = np.concatenate([pts, np.ones((len(pts), 1))], axis=1)
        clip = homo @ (self.projection_matrix(w / h) @ self.view_matrix()).T
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[:, :2] / clip[:, 3:4]
        ndc[clip[:, 3] <= 0] = np.nan
        px = np.stack([(ndc[:, 0] + 1.0) * 0.5 * w, (1.0 - ndc[:, 1]) * 0.5 * h], axis=1)
        return px[0] if single else px

    def ray(self, px, py, size=None) -> tuple[np.ndarray, np.ndarray]:
        """World-space rays through pixel positions: ``(origins, unit directions)``.

        ``px``, ``py`` may be scalars or arrays of one shape; the outputs have that
        shape plus a trailing axis of 3.
        """
        w, h = self.size if size is None else size
        px, py = np.broadcast_arrays(np.asarray(px, dtype=np.float64),
                                     np.asarray(py, dtype=np.float64))
        tan_y = math.tan(math.radians(self.fov_y) / 2.0)
        sx = (2.0 * px / w - 1.0 - self.shift[0]) * tan_y * (w / h)
        sy = (1.0 - 2.0 * py / h - self.shift[1]) * tan_y
        r, u, f = self.basis()
        d = f + sx[..., None] * r + sy[..., None] * u
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        origin = np.broadcast_to(self.position, d.shape).copy()
        return origin, d

    def unproject_to_plane(self, px, py, plane_z: float = 0.0, size=None) -> np.ndarray:
        """World point where the ray through pixel ``(px, py)`` meets the plane ``z = plane_z``.

        Returns shape ``(..., 3)``; NaN where the ray is parallel to the plane or the
        plane lies behind the camera. This puts the mouse pointer on the motion plane.
        """
        origin, d = self.ray(px, py, size)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (plane_z - origin[..., 2]) / d[..., 2]
        t = np.where(np.isfinite(t) & (t > 0), t, np.nan)
        return origin + t[..., None] * d

    # -- movement -----------------------------------------------------------------
    def move(self, offset) -> None:
        """Translate eye and target together by ``offset`` (world units)."""
        offset = np.asarray(offset, dtype=np.float64)
        self.position = self.position + offset
        self.target = self.target + offset

    def orbit(self, yaw: float = 0.0, pitch: float = 0.0) -> None:
        """Rotate the eye about the target: ``yaw`` about ``up``, ``pitch`` about the
        camera's right axis (degrees). Pitch stops short of looking straight along ``up``."""
        arm = self.position - self.target
        radius = float(np.linalg.norm(arm))
        up = _normalised(self.up)
        # Spherical angles of the arm around `up`.
        height = float(arm @ up)
        flat = arm - height * up
        elevation = math.degrees(math.atan2(height, float(np.linalg.norm(flat))))
        elevation = max(-89.0, min(89.0, elevation + pitch))
        if np.linalg.norm(flat) < 1e-12:
            flat = np.cross(up, [1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.cross(up, [0, 0, 1.0])
        flat = _normalised(flat)
        side = np.cross(up, flat)
        a = math.radians(yaw)
        flat = math.cos(a) * flat + math.sin(a) * side
        e = math.radians(elevation)
        self.position = self.target + radius * (math.cos(e) * flat + math.sin(e) * up)

    def zoom(self, factor: float) -> None:
        """Move the eye toward the target (``factor < 1``) or away (``factor > 1``)."""
        self.position = self.target + (self.position - self.target) * float(factor)

    def copy(self) -> "Camera":
        return Camera(self.position, self.target, self.fov_y, self.near, self.far, self.size,
                      self.up, self.shift)

    def __repr__(self):
        p = ", ".join(f"{v:.3g}" for v in self.position)
        t = ", ".join(f"{v:.3g}" for v in self.target)
        return (f"Camera(position=({p}), target=({t}), fov_y={self.fov_y:g}, near={self.near:g}, "
                f"far={self.far:g}, size={self.size})")


def frame_box(lo, hi, size=(1280, 720), fov_y: float = 40.0, direction=(0.0, 0.0, 1.0),
              margin: float = 1.05, up=(0.0, 1.0, 0.0)) -> Camera:
    """A camera that sees the whole axis-aligned box ``[lo, hi]`` (e.g. the fish tank).

    Parameters
    ----------
    lo, hi : array_like of 3 floats
        Opposite corners of the box (world units).
    size : (int, int)
        Viewport size in pixels.
    fov_y : float
        Vertical field of view in degrees.
    direction : array_like of 3 floats
        From the box centre toward the eye; the default looks along -z. Tilt it
        upward (e.g. ``(0, 0.3, 1)``) to look down onto the floor of the tank.
    margin : float
        Extra room around the box (1 = tight fit).

    Returns
    -------
    Camera
        Looking at the box centre from ``centre + distance * direction``, with the
        nearest distance at which all eight corners are inside the view, times
        ``margin``; ``near`` and ``far`` enclose the box.
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    centre = (lo + hi) / 2.0
    cam = Camera(centre + _normalised(direction), centre, fov_y, 0.1, 1000.0, size, up)
    r, u, f = cam.basis()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - centre
    cx, cy, cz = corners @ r, corners @ u, corners @ -f  # cz: toward the eye
    tan_y = math.tan(math.radians(fov_y) / 2.0)
    tan_x = tan_y * cam.aspect
    distance = float(np.max(cz + np.maximum(np.abs(cx) / tan_x, np.abs(cy) / tan_y)))
    distance *= margin
    cam.position = centre - f * distance
    depths = distance - cz
    cam.near = max(1e-3, float(depths.min()) * 0.5)
    cam.far = float(depths.max()) * 2.0 + 1.0
    return cam


def plate_camera(plate_size, size=(1280, 720), fov_y: float = 40.0, plane_z: float = 0.0,
                 depth: float | None = None) -> Camera:
    """A camera that lines a screen-filling background plate up with the world.

    The plate of a bundle is the footage's background: one plate pixel is one world
    unit at depth 1, centred on the origin. A renderer draws it with ``fit="cover"``;
    this camera looks straight down -z at the plane ``z = plane_z`` from the distance
    at which that plane shows exactly the plate pixels ``cover`` leaves visible, so a
    sprite on that plane sits where it would in the footage, and sprites behind it
    (``z < plane_z``) look farther away.

    Parameters
    ----------
    plate_size : (int, int)
        Plate ``(width, height)`` in pixels (``bundle.background.shape[1::-1]``).
    size : (int, int)
        Viewport size in pixels.
    fov_y : float
        Vertical field of view in degrees.
    plane_z : float
        The world plane that matches the plate.
    depth : float, optional
        How far behind the plane the scene reaches (sets ``far``); default: the
        plate's height.
    """
    pw, ph = float(plate_size[0]), float(plate_size[1])
    vw, vh = float(size[0]), float(size[1])
    if min(pw, ph, vw, vh) <= 0:
        raise ValueError(f"plate {plate_size} and viewport {size} must be positive")
    cover = max(vw / pw, vh / ph)  # screen px per plate px, as ImageLayer(fit="cover")
    visible_height = vh / cover
    distance = (visible_height / 2.0) / math.tan(math.radians(fov_y) / 2.0)
    depth = ph if depth is None else float(depth)
    return Camera(position=(0.0, 0.0, plane_z + distance), target=(0.0, 0.0, plane_z),
                  fov_y=fov_y, near=max(1e-3, 0.05 * distance), far=distance + depth + 1.0,
                  size=size)


def footage_camera(camera: dict, frame_size, size=(1280, 720), far_depth: float = 50.0
                   ) -> Camera:
    """The camera that filmed a floor, in world units (bundle meta ``camera``).

    Ground-plane footage is modelled as a level camera at height ``height`` above
    the floor ``y = 0``, looking along -z, whose lens is shifted so that the
    horizon falls on the footage's horizon row (FORMAT.md, "The footage's
    camera"). Its image of the floor is that of the real, tilted camera: a floor
    point at ``(X, 0, -F)`` lands on the footage pixel where a creature at
    lateral offset ``X`` and forward distance ``F`` stood, and a billboard ``s``
    units tall there is as many pixels tall as the creature was. Level means
    upright billboards stay upright.

    The viewport shows the footage the way ``ImageLayer(fit="cover")`` shows the
    plate, so sprites line up with the background whatever the viewport's size.

    Parameters
    ----------
    camera : dict
        ``focal_px``, ``horizon_row``, ``height`` and optionally ``centre``
        ``[cx, cy]`` (default the image centre).
    frame_size : (int, int)
        The footage's ``(W, H)``.
    size : (int, int)
        Viewport size in pixels.
    far_depth : float
        ``far`` clipping distance, in multiples of the focal length.
    """
    fw, fh = float(frame_size[0]), float(frame_size[1])
    vw, vh = float(size[0]), float(size[1])
    focal = float(camera["focal_px"])
    height = float(camera["height"])
    horizon = float(camera["horizon_row"])
    cx = float(camera.get("centre", ((fw - 1) / 2.0,))[0])
    if min(fw, fh, vw, vh, focal, height) <= 0:
        raise ValueError(f"footage camera needs positive sizes, focal and height, got "
                         f"frame {frame_size}, viewport {size}, {camera}")
    cover = max(vw / fw, vh / fh)  # screen px per footage px, as ImageLayer(fit="cover")
    # Footage pixel centres (u, v) sit at continuous (u + 0.5, v + 0.5); the cover
    # fit centres the footage in the viewport.
    axis_x = vw / 2.0 + (cx + 0.5 - fw / 2.0) * cover
    axis_y = vh / 2.0 + (horizon + 0.5 - fh / 2.0) * cover
    shift = (2.0 * axis_x / vw - 1.0, 1.0 - 2.0 * axis_y / vh)
    fov_y = 2.0 * math.degrees(math.atan((vh / 2.0) / (focal * cover)))
    eye = (0.0, height, 0.0)
    return Camera(position=eye, target=(0.0, height, -1.0), fov_y=fov_y,
                  near=max(1e-3, 0.02 * focal), far=far_depth * focal, size=size, shift=shift)

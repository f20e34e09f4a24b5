"""Cameras that frame the arm: every view, at every aspect ratio, fits the arm's workspace.

A view is a direction (azimuth, elevation): ``free`` is an overview of its own, a camera of
the model (front, side, perspective, below) keeps the bearing from its position to the
workspace centre.  The camera is a free ``mjvCamera`` that looks at the centre of the points
to frame (``workspace_points``: mount, fully elongated arm, props; plus what a run adds) from
the distance at which all of them fit the vertical and the horizontal field of view
(``frame_camera``), so a 16:9 side view is as full as a 4:3 one.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from stiffflop_sim.errors import UserInputError
from stiffflop_sim.params import DEFAULT
from stiffflop_sim.physics.layout import ArmLayout
from stiffflop_sim.video import overlay

__all__ = [
    "camera_names",
    "check_camera",
    "frame_camera",
    "framed_camera",
    "geom_id",
    "view_direction",
    "workspace_points",
]

FRAME_MARGIN = 0.06  # of the frame kept free on each side of the framed points
MIN_CAMERA_DISTANCE = 0.05  # m: a floor for degenerate point sets (one point)
# m: the camera stays this far short of every framed point (a point on the view axis fits
# any distance), well beyond MuJoCo's near plane (znear 0.01 x extent 0.25 = 2.5 mm)
NEAR_CLEARANCE = 0.02
# ``free``: an overview from the side opposite ``perspective`` (azimuth 135, elevation -15),
# looking down more steeply, onto the tissue surface and the markers' feet
FREE_AZIMUTH, FREE_ELEVATION = 45.0, -35.0  # deg


def camera_names(model: mujoco.MjModel) -> list[str]:
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]


def workspace_points(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """World points (P, 3) every view frames, whatever the run does: the mount, the arm
    hanging straight at full elongation (1 + max_elongation) sum(L0) and the corners of the
    scene's props (tissue block, trocar, mount plate: every geom off the arm that is not a
    plane and smaller than the arm; so not the abdominal wall, a backdrop wider than the
    workspace).  ``data`` holds the kinematics of a pose."""
    layout = ArmLayout(model)
    origin, rot = layout.base_frame(data)
    full = (1.0 + DEFAULT.module.max_elongation) * float(layout.rest_length.sum())
    points = [origin, origin + rot[:, 2] * full]
    arm = np.concatenate(overlay.module_link_geoms(model))
    for geom in range(model.ngeom):
        if (
            geom in arm
            or geom == geom_id(model, "tip_target")
            or model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_PLANE
            or model.geom_rbound[geom] >= full
        ):
            continue
        centre, half = model.geom_aabb[geom, :3], model.geom_aabb[geom, 3:]
        corners = centre + half * np.array(np.meshgrid(*[(-1, 1)] * 3)).reshape(3, -1).T
        xmat = data.geom_xmat[geom].reshape(3, 3)
        points.extend(data.geom_xpos[geom] + corners @ xmat.T)
    return np.array(points)


def geom_id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def frame_camera(
    points: np.ndarray,
    *,
    azimuth: float,
    elevation: float,
    fovy: float,
    aspect: float,
    margin: float = FRAME_MARGIN,
) -> mujoco.MjvCamera:
    """A free camera from (``azimuth``, ``elevation``) deg that fits the world points (P, 3).

    It looks at the centre of their bounding box; with forward f, up u and right r of the
    view, a point q (relative to the look-at) at distance d is in frame when
    |q.u| <= tan(fovy/2) (q.f + d) and |q.r| <= aspect tan(fovy/2) (q.f + d), so
    d = max over points of |q.u| / t_v - q.f and |q.r| / t_h - q.f, with t_v, t_h the
    tangents shrunk by ``margin`` (a fraction of the frame kept free on each side), and
    d >= ``NEAR_CLEARANCE`` - q.f so that no point lies behind or on the lens.
    """
    points = np.atleast_2d(points)
    lookat = 0.5 * (points.min(axis=0) + points.max(axis=0))
    az, el = math.radians(azimuth), math.radians(elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    right = np.cross(forward, up)
    tan_v = math.tan(math.radians(fovy) / 2.0) * (1.0 - 2.0 * margin)
    tan_h = aspect * tan_v
    rel = points - lookat
    depth = rel @ forward
    needed = np.maximum(np.abs(rel @ up) / tan_v, np.abs(rel @ right) / tan_h) - depth
    needed = np.maximum(needed, NEAR_CLEARANCE - depth)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = max(float(needed.max()), MIN_CAMERA_DISTANCE)
    cam.azimuth, cam.elevation = azimuth, elevation
    return cam


def view_direction(model: mujoco.MjModel, data: mujoco.MjData, camera: str, lookat) -> tuple:
    """(azimuth, elevation) deg of a named view: ``free`` is its own overview; a model camera
    keeps its bearing, the direction from its position to ``lookat`` (3,)."""
    names = camera_names(model)
    if camera == "free":
        return FREE_AZIMUTH, FREE_ELEVATION
    if camera not in names:
        raise UserInputError(f"unknown camera {camera!r}; the model has {names} or 'free'")
    bearing = np.asarray(lookat) - data.cam_xpos[names.index(camera)]
    bearing /= np.linalg.norm(bearing)
    azimuth = math.degrees(math.atan2(bearing[1], bearing[0]))
    return azimuth, math.degrees(math.asin(np.clip(bearing[2], -1.0, 1.0)))


def check_camera(model: mujoco.MjModel, camera: str) -> None:
    names = camera_names(model)
    if camera != "free" and camera not in names:
        raise UserInputError(f"unknown camera {camera!r}; the model has {names} or 'free'")


def framed_camera(model, data, camera: str, points, width: int, height: int):
    """The free camera of view ``camera`` that frames ``points`` (P, 3) at width/height."""
    lookat = 0.5 * (points.min(axis=0) + points.max(axis=0))
    mujoco.mj_camlight(model, data)  # camera positions (mj_kinematics leaves them)
    azimuth, elevation = view_direction(model, data, camera, lookat)
    return frame_camera(
        points,
        azimuth=azimuth,
        elevation=elevation,
        fovy=float(model.vis.global_.fovy),
        aspect=width / height,
    )

"""Pinhole cameras in PyBullet's OpenGL convention, and back-projection of depth to world points."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pybullet as p


@dataclass(frozen=True)
class Camera:
    view: np.ndarray  # 4x4 world -> eye (row-major here; PyBullet wants column-major lists)
    proj: np.ndarray  # 4x4 eye -> clip
    width: int
    height: int

    @classmethod
    def look_at(cls, focus: Sequence[float], distance: float, yaw_deg: float, pitch_deg: float,
                width: int = 640, height: int = 480, fov_deg: float = 60.0, near: float = 0.05,
                far: float = 4.0) -> "Camera":
        view = p.computeViewMatrixFromYawPitchRoll(list(map(float, focus)), float(distance),
                                                   float(yaw_deg), float(pitch_deg), 0.0, 2)
        proj = p.computeProjectionMatrixFOV(float(fov_deg), width / height, float(near), float(far))
        return cls(np.array(view).reshape(4, 4).T, np.array(proj).reshape(4, 4).T, int(width),
                   int(height))

    @property
    def position(self) -> np.ndarray:
        return np.linalg.inv(self.view)[:3, 3]

    def pybullet_args(self) -> dict:
        return {"width": self.width, "height": self.height,
                "viewMatrix": self.view.T.ravel().tolist(),
                "projectionMatrix": self.proj.T.ravel().tolist()}

    def unproject(self, depth_buffer: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """World points of the masked pixels, from PyBullet's non-linear depth buffer in [0, 1]."""
        v, u = np.nonzero(mask)
        x = 2.0 * (u + 0.5) / self.width - 1.0
        y = 1.0 - 2.0 * (v + 0.5) / self.height
        z = 2.0 * depth_buffer[v, u] - 1.0
        clip = np.stack([x, y, z, np.ones_like(x)], 1)
        world = clip @ np.linalg.inv(self.proj @ self.view).T
        return world[:, :3] / world[:, 3:4]


def cameras_from_config(cfg: Mapping) -> list[Camera]:
    """The fixed cameras of a scene config (`conf/scene/*.yaml`, key `cameras`)."""
    return [Camera.look_at(cfg["focus"], cfg["distance"], yaw, cfg["pitch_deg"], cfg["width"],
                           cfg["height"], cfg["fov_deg"], cfg["near"], cfg["far"])
            for yaw in cfg["yaws_deg"]]


def random_cameras(rng: np.random.Generator, focus: Sequence[float], n: int,
                   distance: Sequence[float], pitch_deg: Sequence[float], width: int, height: int,
                   fov_deg: float = 60.0, near: float = 0.05, far: float = 4.0) -> list[Camera]:
    """`n` cameras looking at `focus` from random yaw, pitch (below 0 = from above) and distance."""
    yaw0 = rng.uniform(0, 360)
    cams = []
    for k in range(n):
        yaw = yaw0 + 360.0 * k / n + rng.uniform(-30, 30)
        cams.append(Camera.look_at(focus, rng.uniform(*distance), yaw, rng.uniform(*pitch_deg),
                                   width, height, fov_deg, near, far))
    return cams


def linear_depth(camera: Camera, depth_buffer: np.ndarray) -> np.ndarray:
    """Metric depth along the camera's axis (metres, > 0) from PyBullet's depth buffer in [0, 1];
    pixels at the far plane (nothing hit) are infinite."""
    a, b = camera.proj[2, 2], camera.proj[2, 3]     # z_ndc = (a z_eye + b) / -z_eye
    z_ndc = 2.0 * np.asarray(depth_buffer, np.float64) - 1.0
    depth = b / (z_ndc + a)
    return np.where(depth_buffer >= 1.0 - 1e-7, np.inf, depth)


@dataclass(frozen=True)
class DepthViews:
    """What the cameras saw: per camera the metric depth image and which object each pixel shows.

    `labels[k]` holds small integers: `roles[name]` for a named object's pixels, -1 for anything
    else hit (table, other objects; an unsegmented scene names its other objects `obstacle`), -2
    where the ray hit nothing. Used to tell the observed free
    space from the inside of an object (`inside`): a point one camera saw through is free."""
    cameras: tuple
    depth: np.ndarray               # (K, H, W) metres, inf where nothing was hit
    labels: np.ndarray              # (K, H, W) int
    roles: Mapping[str, int]

    def project(self, k: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel rows, columns and depths of world points in camera k; rows/cols -1 off image."""
        cam = self.cameras[k]
        eye = np.c_[points, np.ones(len(points))] @ cam.view.T
        clip = eye @ cam.proj.T
        z = -eye[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = clip[:, :2] / clip[:, 3:4]
        col = np.floor((ndc[:, 0] + 1.0) * 0.5 * cam.width)
        row = np.floor((1.0 - ndc[:, 1]) * 0.5 * cam.height)
        ok = (z > 0) & (col >= 0) & (col < cam.width) & (row >= 0) & (row < cam.height)
        return np.where(ok, row, -1).astype(int), np.where(ok, col, -1).astype(int), z

    def points_of(self, role: str) -> np.ndarray:
        """(N, 3) world points of every pixel labelled `role`, from all cameras (the object's cloud
        as these views saw it)."""
        if role not in self.roles:
            raise KeyError(f"no object '{role}' in these views (have {sorted(self.roles)})")
        out = []
        for k, cam in enumerate(self.cameras):
            v, u = np.nonzero((self.labels[k] == self.roles[role]) & np.isfinite(self.depth[k]))
            z = self.depth[k, v, u]
            x = (2.0 * (u + 0.5) / cam.width - 1.0 + cam.proj[0, 2]) * z / cam.proj[0, 0]
            y = (1.0 - 2.0 * (v + 0.5) / cam.height + cam.proj[1, 2]) * z / cam.proj[1, 1]
            eye = np.stack([x, y, -z, np.ones_like(z)], 1)
            out.append((eye @ np.linalg.inv(cam.view).T)[:, :3])
        return np.concatenate(out) if out else np.zeros((0, 3))

    def inside(self, points: np.ndarray, role: str, max_behind: float = 0.05) -> np.ndarray:
        """(N,) bool: whether each world point may be inside the object `role`: no camera saw
        through it (every camera that images it sees something nearer), and at least one sees it
        behind that object's surface by at most `max_behind` metres along its ray."""
        if role not in self.roles:
            raise KeyError(f"no object '{role}' in these views (have {sorted(self.roles)})")
        code = self.roles[role]
        points = np.asarray(points, np.float64)
        seen_free = np.zeros(len(points), bool)
        behind = np.zeros(len(points), bool)
        for k in range(len(self.cameras)):
            row, col, z = self.project(k, points)
            ok = row >= 0
            d = np.full(len(points), np.inf)
            lab = np.full(len(points), -2)
            d[ok], lab[ok] = self.depth[k, row[ok], col[ok]], self.labels[k, row[ok], col[ok]]
            seen_free |= ok & (d > z)
            behind |= ok & (lab == code) & (z - d <= max_behind)
        return ~seen_free & behind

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

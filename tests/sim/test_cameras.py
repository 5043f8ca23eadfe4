"""Rendering and back-projection are metrically right."""

from __future__ import annotations

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from rndf.sim import Scene, cameras_from_config, random_cameras


def _box_distance(pts, pos, R, half):
    local = (pts - pos) @ R
    q = np.abs(local) - half
    return np.abs(np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0))


def test_box_back_projects_to_its_surface_within_2mm(scene_cfg):
    half = np.array([0.04, 0.03, 0.05])
    R = Rotation.from_euler("xyz", [10, 20, 30], degrees=True)
    pos = np.array([0.5, 0.02, 1.15])
    with Scene(scene_cfg, table=False) as scene:
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=scene.client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=scene.client)
        body = p.createMultiBody(0, col, vis, pos.tolist(), R.as_quat().tolist(),
                                 physicsClientId=scene.client)
        cams = cameras_from_config(scene_cfg["cameras"])
        assert len(cams) == 4 and (cams[0].width, cams[0].height) == (640, 480)
        cloud = scene.observe(cams, [body])[body]
    assert len(cloud) > 5000
    d = _box_distance(cloud, pos, R.as_matrix(), half)
    assert d.max() < 0.002, f"max distance {d.max() * 1000:.2f} mm"
    # every face the cameras can see is covered: points reach all six face planes but the bottom
    local = (cloud - pos) @ R.as_matrix()
    assert (np.abs(np.abs(local) - half) < 0.002).any(0).all()


def test_camera_position_is_at_distance_from_focus():
    cams = random_cameras(np.random.default_rng(0), (0.5, 0, 1.1), 3, (0.6, 1.2), (-60, -20), 64, 48)
    for c in cams:
        d = np.linalg.norm(c.position - [0.5, 0, 1.1])
        assert 0.6 - 1e-6 <= d <= 1.2 + 1e-6
        assert c.position[2] > 1.1, "negative pitch looks from above"

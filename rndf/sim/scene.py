"""A PyBullet DIRECT scene with a table, object instances, cameras and fixed-step physics.

Physics always advances by a fixed number of `stepSimulation` calls, never by wall-clock time,
so that a rollout is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pybullet as p

from rndf.errors import MeshError
from rndf.geometry import pos_quat_to_pose, pose_to_pos_quat
from rndf.objects.instance import ObjectInstance
from rndf.sim.cameras import Camera, DepthViews, linear_depth


@dataclass
class SceneCloud:
    """`Scene.observe_scene`'s result: per point (N) its world position, body id and pixel
    (camera, row, column); per camera the metric depth and segmentation images (K, H, W)."""
    points: np.ndarray
    bodies: np.ndarray
    pixels: np.ndarray
    depth: np.ndarray
    seg: np.ndarray


class Scene:
    def __init__(self, cfg: Mapping, table: bool = True):
        self.cfg = cfg
        self.client = p.connect(p.DIRECT)
        phys = cfg["physics"]
        p.setGravity(0, 0, float(phys["gravity"]), physicsClientId=self.client)
        p.setPhysicsEngineParameter(fixedTimeStep=float(phys["time_step"]),
                                    numSolverIterations=int(phys["solver_iterations"]),
                                    deterministicOverlappingPairs=1, physicsClientId=self.client)
        self.table_id = self._add_table(cfg["table"]) if table else None
        self.bodies: dict[int, ObjectInstance] = {}

    # -- life cycle -------------------------------------------------------------------------
    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- bodies -----------------------------------------------------------------------------
    def _add_table(self, t: Mapping) -> int:
        half = np.asarray(t["size"], float) / 2
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=self.client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half.tolist(), rgbaColor=[0.6, 0.5, 0.4, 1],
                                  physicsClientId=self.client)
        pos = [float(t["center"][0]), float(t["center"][1]), float(t["top_height"]) - half[2]]
        return p.createMultiBody(0, col, vis, pos, physicsClientId=self.client)

    @property
    def table_top(self) -> float:
        return float(self.cfg["table"]["top_height"])

    def add_object(self, inst: ObjectInstance, pose: np.ndarray, scale: Sequence[float] = (1, 1, 1),
                   fixed: bool = False, density: float = 600.0, rgba=(0.8, 0.3, 0.3, 1)) -> int:
        """Load an instance with its canonical frame at `pose`; `fixed` bodies never move."""
        scale = [float(s) for s in scale]
        vis = p.createVisualShape(p.GEOM_MESH, fileName=str(inst.visual_path), meshScale=scale,
                                  rgbaColor=list(rgba), physicsClientId=self.client)
        col = p.createCollisionShape(p.GEOM_MESH, fileName=str(inst.collision_path), meshScale=scale,
                                     physicsClientId=self.client)
        if vis < 0 or col < 0:
            raise MeshError(f"PyBullet could not load the meshes of {inst.name} ({inst.visual_path})")
        mass = 0.0 if fixed else float(density * inst.meta["volume"] * np.prod(scale))
        com = (np.asarray(inst.meta["center_of_mass"]) * scale).tolist()
        pos, quat = pose_to_pos_quat(pose)
        body = p.createMultiBody(mass, col, vis, pos, quat, baseInertialFramePosition=com,
                                 physicsClientId=self.client)
        self._com[body] = np.asarray(com)
        self.bodies[body] = inst
        return body

    @property
    def _com(self) -> dict:
        if not hasattr(self, "_com_offsets"):
            self._com_offsets: dict[int, np.ndarray] = {}
        return self._com_offsets

    def remove(self, body: int) -> None:
        p.removeBody(body, physicsClientId=self.client)
        self.bodies.pop(body, None)
        self._com.pop(body, None)

    def set_pose(self, body: int, pose: np.ndarray) -> None:
        """Put the body's canonical (mesh) frame at `pose` and zero its velocity."""
        world_com = pose[:3, :3] @ self._com.get(body, np.zeros(3)) + pose[:3, 3]
        _, quat = pose_to_pos_quat(pose)
        p.resetBasePositionAndOrientation(body, world_com.tolist(), quat, physicsClientId=self.client)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)

    def pose(self, body: int) -> np.ndarray:
        """The pose of the body's canonical (mesh) frame (PyBullet reports its centre of mass)."""
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        pose = pos_quat_to_pose(pos, quat)
        pose[:3, 3] -= pose[:3, :3] @ self._com.get(body, np.zeros(3))
        return pose

    # -- physics ----------------------------------------------------------------------------
    def step(self, n: int) -> None:
        for _ in range(int(n)):
            p.stepSimulation(physicsClientId=self.client)

    def contacts(self, a: int, b: int) -> list:
        """Contacts between two bodies found by the last physics step."""
        return list(p.getContactPoints(a, b, physicsClientId=self.client))

    def touching(self, a: int, b: int, margin: float = 0.0) -> bool:
        """Whether two bodies are within `margin` of each other at their current poses."""
        return len(p.getClosestPoints(a, b, float(margin), physicsClientId=self.client)) > 0

    def penetration(self, a: int, b: int) -> float:
        """Deepest penetration (metres, >= 0) between two bodies at their current poses."""
        pts = p.getClosestPoints(a, b, 0.0, physicsClientId=self.client)
        return max([-c[8] for c in pts], default=0.0)

    # -- sensing ----------------------------------------------------------------------------
    def render(self, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """(depth buffer in [0, 1], segmentation ids), each (height, width)."""
        _, _, _, depth, seg = p.getCameraImage(**camera.pybullet_args(), renderer=p.ER_TINY_RENDERER,
                                               physicsClientId=self.client)
        shape = (camera.height, camera.width)
        return np.asarray(depth, np.float64).reshape(shape), np.asarray(seg, np.int64).reshape(shape)

    def render_rgb(self, camera: Camera) -> np.ndarray:
        """A colour image (height, width, 3) uint8 from PyBullet's CPU renderer, lit from above."""
        rgb = p.getCameraImage(**camera.pybullet_args(), renderer=p.ER_TINY_RENDERER, shadow=1,
                               lightDirection=[0.4, -0.6, 1.0], physicsClientId=self.client)[2]
        return np.asarray(rgb, np.uint8).reshape(camera.height, camera.width, 4)[..., :3]

    def observe(self, cameras: Sequence[Camera], bodies: Sequence[int], depth_noise_std: float = 0.0,
                rng: np.random.Generator | None = None, max_dist_from_mean: float | None = None
                ) -> dict[int, np.ndarray]:
        """Fused world-frame segmented point clouds, one per body (possibly empty)."""
        return self._observe(cameras, bodies, depth_noise_std, rng, max_dist_from_mean, None)[0]

    def observe_views(self, cameras: Sequence[Camera], bodies: Sequence[int], depth_noise_std: float = 0.0,
                      rng: np.random.Generator | None = None, max_dist_from_mean: float | None = None,
                      names: Mapping[int, str] | None = None) -> tuple[dict[int, np.ndarray], DepthViews]:
        """`observe`'s clouds and the views they came from (`DepthViews`, noise-free depth), the
        bodies labelled by `names` (body -> role name; default the body ids as strings)."""
        return self._observe(cameras, bodies, depth_noise_std, rng, max_dist_from_mean,
                             {b: str(b) for b in bodies} if names is None else dict(names))

    def observe_scene(self, cameras: Sequence[Camera]) -> "SceneCloud":
        """The unsegmented scene: every pixel's world point that hit something (the table and every
        object alike), fused over the cameras, with the body id each shows (the simulator's labels:
        to measure a segmentation with, not to segment by), its pixel and the cameras' images."""
        points, bodies, pixels, depths, segs = [], [], [], [], []
        for k, cam in enumerate(cameras):
            depth, seg = self.render(cam)
            hit = seg >= 0
            rows, cols = np.nonzero(hit)
            points.append(cam.unproject(depth, hit))
            bodies.append(seg[hit])
            pixels.append(np.stack([np.full(len(rows), k), rows, cols], 1))
            depths.append(linear_depth(cam, depth))
            segs.append(seg)
        return SceneCloud(np.concatenate(points), np.concatenate(bodies), np.concatenate(pixels),
                          np.stack(depths), np.stack(segs))

    def _observe(self, cameras, bodies, depth_noise_std, rng, max_dist_from_mean, names):
        """The clouds, and with `names` (body -> role name) the views; without them (`observe`, the
        training-data and demo hot paths) no depth image is converted or kept."""
        clouds: dict[int, list[np.ndarray]] = {b: [] for b in bodies}
        roles = None if names is None else {names[b]: i for i, b in enumerate(bodies)}
        depths, labels = [], []
        for cam in cameras:
            depth, seg = self.render(cam)
            if roles is not None:
                lab = np.where(seg >= 0, -1, -2)
                for b in bodies:
                    lab[seg == b] = roles[names[b]]
                depths.append(linear_depth(cam, depth))
                labels.append(lab)
            for b in bodies:
                pts = cam.unproject(depth, seg == b)
                if depth_noise_std > 0 and len(pts):
                    ray = pts - cam.position
                    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
                    pts = pts + ray * rng.normal(0.0, depth_noise_std, size=(len(pts), 1))
                clouds[b].append(pts)
        out = {}
        for b, parts in clouds.items():
            pts = np.concatenate(parts) if parts else np.zeros((0, 3))
            if max_dist_from_mean is not None and len(pts):
                pts = pts[np.linalg.norm(pts - pts.mean(0), axis=1) <= max_dist_from_mean]
            out[b] = pts
        views = None if roles is None else DepthViews(tuple(cameras), np.stack(depths), np.stack(labels), roles)
        return out, views

"""The Franka Panda of pybullet_data in a `Scene`: joints, forward and inverse kinematics, and
collision queries against the scene's bodies.

    panda = Panda(scene, RobotSettings())
    q = panda.ik(T_grasp_target)          # 7 joint angles, or `Unreachable`
    panda.in_collision(q, obstacles=[scene.table_id, parent_body])

The end effector is the URDF's `panda_grasptarget` frame: between the fingertips, z along the
approach direction, y across the fingers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.geometry import pos_quat_to_pose, pose_to_pos_quat
from rndf.settings import RobotSettings

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
GRASP_TARGET_LINK = 11
FINGER_OPEN = 0.04              # metres per finger (the URDF's limit)
FINGER_FRICTION = 1.0           # the pads' friction coefficient (PyBullet multiplies it by the object's)


class Unreachable(RndfError):
    """No joint angles within the limits put the end effector at the pose asked for."""


def _urdf() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"


class Panda:
    def __init__(self, scene, settings: RobotSettings | None = None):
        self.scene, self.s = scene, settings or RobotSettings()
        self.client = scene.client
        yaw = np.radians(self.s.base_yaw_deg)
        base = [float(self.s.base[0]), float(self.s.base[1]), scene.table_top if scene.table_id is not None else 0.0]
        self.body = p.loadURDF(str(_urdf()), base, p.getQuaternionFromEuler([0, 0, yaw]), useFixedBase=True,
                               flags=p.URDF_USE_SELF_COLLISION, physicsClientId=self.client)
        info = [p.getJointInfo(self.body, j, physicsClientId=self.client) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.home = np.asarray(self.s.home, float)
        if self.home.shape != (7,) or not self.within_limits(self.home):
            raise RndfError(f"robot.home must be 7 joint angles within the Panda's limits, not {self.s.home}")
        for j in FINGER_JOINTS:
            p.changeDynamics(self.body, j, lateralFriction=FINGER_FRICTION, physicsClientId=self.client)
        self._self_pairs = set(self._distant_link_pairs())
        self.set_joints(self.home)
        self.set_fingers(FINGER_OPEN)

    # -- state -------------------------------------------------------------------------------
    def within_limits(self, q) -> bool:
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - 1e-9) and np.all(q <= self.upper + 1e-9))

    def set_joints(self, q) -> None:
        """Teleport the arm (no dynamics): for kinematics and collision queries."""
        for j, v in zip(ARM_JOINTS, np.asarray(q, float)):
            p.resetJointState(self.body, j, float(v), physicsClientId=self.client)

    def set_fingers(self, opening: float) -> None:
        for j in FINGER_JOINTS:
            p.resetJointState(self.body, j, float(opening), physicsClientId=self.client)

    def joints(self) -> np.ndarray:
        return np.array([p.getJointState(self.body, j, physicsClientId=self.client)[0] for j in ARM_JOINTS])

    def fingers(self) -> float:
        return float(np.mean([p.getJointState(self.body, j, physicsClientId=self.client)[0] for j in FINGER_JOINTS]))

    def ee_pose(self, q=None) -> np.ndarray:
        """4x4 world pose of the grasp target frame (at `q`, which the arm is then left at)."""
        if q is not None:
            self.set_joints(q)
        s = p.getLinkState(self.body, GRASP_TARGET_LINK, computeForwardKinematics=True, physicsClientId=self.client)
        return pos_quat_to_pose(s[4], s[5])

    # -- kinematics ----------------------------------------------------------------------------
    def ik(self, target: np.ndarray, obstacles: Sequence[int] = (), attached: Sequence[tuple[int, np.ndarray]] = (),
           mounted_on: int | None = None, seed: int | None = None, near=None) -> np.ndarray:
        """Joint angles within the limits that put the grasp target frame at `target` (4x4), within
        `ik_position_tol` and `ik_rotation_tol_deg`, and touch nothing (`in_collision` with these
        obstacles): PyBullet's damped least squares from `near` (joint angles: a solution near them,
        for a straight motion from there; None: from home), then from random seeds;
        `Unreachable` (with the closest miss, or how many solutions collided) when none does."""
        pos, quat = pose_to_pos_quat(np.asarray(target, float))
        rng = np.random.default_rng(self.s.seed if seed is None else seed)
        saved = self.joints()
        best, colliding = (np.inf, np.inf), 0
        try:
            for k in range(self.s.ik_tries):
                first = self.home if near is None else np.asarray(near, float)
                self.set_joints(first if k == 0 else rng.uniform(self.lower, self.upper))
                for _ in range(10):     # re-linearised from where the last solve ended
                    q = np.array(p.calculateInverseKinematics(
                        self.body, GRASP_TARGET_LINK, list(pos), list(quat), lowerLimits=self.lower.tolist(),
                        upperLimits=self.upper.tolist(), jointRanges=(self.upper - self.lower).tolist(),
                        restPoses=first.tolist(), maxNumIterations=200, residualThreshold=1e-6,
                        physicsClientId=self.client))[:7]
                    q = np.clip(q, self.lower, self.upper)
                    dp, dr = self._error(q, pos, quat)
                    if dp < self.s.ik_position_tol and dr < self.s.ik_rotation_tol_deg:
                        if not self.in_collision(q, obstacles, attached, mounted_on):
                            return q
                        colliding += 1
                        break
                    best = min(best, (dp, dr))
        finally:
            self.set_joints(saved)
        where = np.round(pos, 3).tolist()
        if colliding:
            raise Unreachable(f"every Panda joint solution reaching the pose at {where} collides ({colliding} found)")
        raise Unreachable(f"no Panda joint angles reach the pose at {where} "
                          f"(closest: {best[0] * 1000:.0f} mm, {best[1]:.0f} degrees off)")

    def _error(self, q, pos, quat) -> tuple[float, float]:
        T = self.ee_pose(q)
        dr = (Rotation.from_matrix(T[:3, :3]).inv() * Rotation.from_quat(quat)).magnitude()
        return float(np.linalg.norm(T[:3, 3] - pos)), float(np.degrees(dr))

    # -- collisions ----------------------------------------------------------------------------
    def _distant_link_pairs(self) -> list[tuple[int, int]]:
        """Link pairs more than two joints apart in the kinematic tree (nearer ones touch by design)."""
        n = p.getNumJoints(self.body, physicsClientId=self.client)
        parent = {j: p.getJointInfo(self.body, j, physicsClientId=self.client)[16] for j in range(n)}

        def chain(link):
            out = [link]
            while link != -1:
                link = parent[link]
                out.append(link)
            return out

        pairs = []
        for a in range(-1, n):
            for b in range(a + 1, n):
                ca, cb = chain(a), chain(b)
                common = next(x for x in ca if x in cb)
                if ca.index(common) + cb.index(common) > 2:
                    pairs.append((a, b))
        return pairs

    def in_collision(self, q, obstacles: Sequence[int] = (), attached: Sequence[tuple[int, np.ndarray]] = (),
                     mounted_on: int | None = None) -> bool:
        """Whether the arm at `q` (with `attached` bodies, each with its PyBullet base frame at
        ee_pose @ its 4x4 offset) touches
        an obstacle or itself; `mounted_on` (the table) may touch the base and the first link."""
        saved = [(b, p.getBasePositionAndOrientation(b, physicsClientId=self.client),
                  p.getBaseVelocity(b, physicsClientId=self.client)) for b, _ in attached]
        try:
            return self._in_collision(q, obstacles, attached, mounted_on)
        finally:      # a held body is put back where it was (a query never moves a body in the physics)
            for b, (pos, quat), (lin, ang) in saved:
                p.resetBasePositionAndOrientation(b, pos, quat, physicsClientId=self.client)
                p.resetBaseVelocity(b, lin, ang, physicsClientId=self.client)

    def _in_collision(self, q, obstacles, attached, mounted_on) -> bool:
        T = self.ee_pose(q)
        m = self.s.collision_margin
        for body, offset in attached:
            pos, quat = pose_to_pos_quat(T @ offset)
            p.resetBasePositionAndOrientation(body, pos, quat, physicsClientId=self.client)
        p.performCollisionDetection(physicsClientId=self.client)
        for c in p.getContactPoints(self.body, self.body, physicsClientId=self.client):   # self-collision
            if (min(c[3], c[4]), max(c[3], c[4])) in self._self_pairs:
                return True
        moving = [self.body] + [b for b, _ in attached]
        for obstacle in obstacles:
            for body in moving:
                hits = p.getClosestPoints(body, obstacle, m, physicsClientId=self.client)
                if body == self.body and obstacle == mounted_on:
                    hits = [h for h in hits if h[3] not in (-1, 0)]
                if hits:
                    return True
        for body, _ in attached:      # a held object may touch the fingers and the hand, not the arm
            hits = p.getClosestPoints(body, self.body, m, physicsClientId=self.client)
            if any(h[4] < 7 for h in hits):
                return True
        return False

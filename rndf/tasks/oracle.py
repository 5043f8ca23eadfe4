"""Oracle relations from semantic frames: how demonstrations (and tests) place the child.

A relation is the child's canonical frame expressed in the parent's canonical frame (4x4).
"""

from __future__ import annotations

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import make_pose
from rndf.objects.instance import ObjectInstance
from rndf.sim.scene import Scene
from rndf.tasks.spec import RelationSpec


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _frame_rotation(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    return np.stack([x, y, z], axis=1)


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(_unit(axis) * angle).as_matrix()


def hang_relation(parent: ObjectInstance, child: ObjectInstance, rel: RelationSpec,
                  rng: np.random.Generator) -> np.ndarray:
    """The child frame's origin on the parent's axis (base -> tip), the child frame's axis along it,
    and the child's up as close to the parent's up as that allows."""
    base, _ = parent.frame(rel.parent_base_frame)
    tip, _ = parent.frame(rel.parent_frame)
    d = _unit(tip - base)
    point = base + rng.uniform(*rel.along) * (tip - base)
    origin, hole_axis = child.frame(rel.child_frame)
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    y = sign * d                                   # where the child's hole axis goes
    up = np.array([0.0, 0.0, 1.0])
    z = _unit(up - up.dot(y) * y)
    # the child's own (hole axis, up) pair, completed to a frame, maps onto (y, z)
    cy = _unit(hole_axis)
    cz = _unit(up - up.dot(cy) * cy)
    R = _frame_rotation(np.cross(y, z), y, z) @ _frame_rotation(np.cross(cy, cz), cy, cz).T
    return make_pose(R, point - R @ origin)


def rest_on_relation(scene: Scene, parent: ObjectInstance, child: ObjectInstance, rel: RelationSpec,
                     rng: np.random.Generator) -> np.ndarray:
    """The child frame (pointing against the parent frame's axis) on the parent frame's axis, at the
    lowest height where the collision shapes do not overlap, plus `clearance`; random spin about it."""
    p_origin, p_axis = parent.frame(rel.parent_frame)
    c_origin, c_axis = child.frame(rel.child_frame)
    p_axis, c_axis = _unit(p_axis), _unit(c_axis)
    from rndf.geometry import rotation_between

    R = _about(p_axis, rng.uniform(0, 2 * np.pi)) @ rotation_between(c_axis, -p_axis)

    def pose_at(h: float) -> np.ndarray:
        return make_pose(R, p_origin + h * p_axis - R @ c_origin)

    lift = make_pose(None, (0.0, 0.0, 2.0))   # away from the table and anything else
    pb = scene.add_object(parent, lift, fixed=True)
    # dynamic (never stepped here): PyBullet reports no closest points between two static bodies
    cb = scene.add_object(child, lift @ pose_at(0.2), fixed=False)
    try:
        def overlaps(h: float) -> bool:
            scene.set_pose(cb, lift @ pose_at(h))
            return scene.penetration(pb, cb) > 1e-4

        lo, hi = -0.05, 0.2
        if overlaps(hi):
            raise RndfError(f"{child.name} overlaps {parent.name} even {hi} m along "
                            f"'{rel.parent_frame}'; check the semantic frames")
        if not overlaps(lo):
            hi = lo
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if overlaps(mid) else (lo, mid)
    finally:
        scene.remove(cb)
        scene.remove(pb)
    return pose_at(hi + rel.clearance)


def oracle_relation(scene: Scene, parent: ObjectInstance, child: ObjectInstance, rel: RelationSpec,
                    rng: np.random.Generator) -> np.ndarray:
    if rel.kind == "hang":
        return hang_relation(parent, child, rel, rng)
    return rest_on_relation(scene, parent, child, rel, rng)

"""The relation kinds a task config names (`relation.kind` in conf/task/<t>.yaml).

A kind says how the oracle places the child on the parent (demonstrations, tests, the oracle
method) and where on the parent the child frame must end (the per-trial diagnostics of
`rndf.evaluation.relational`). A relation is the child's canonical frame expressed in the
parent's canonical frame (4x4). To add a kind, subclass `RelationKind` here,
`class Screw(RelationKind, name="screw")`, which registers it under that name; the fields of
`RelationSpec` it reads go in `needs`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import make_pose, rotation_between
from rndf.tasks.registry import Registry

if TYPE_CHECKING:
    from rndf.objects.instance import ObjectInstance
    from rndf.sim.scene import Scene
    from rndf.tasks.spec import RelationSpec


RELATIONS: Registry[RelationKind] = Registry("relation.kind")


class RelationKind:
    """A relation kind; `class K(RelationKind, name="k")` registers an instance in RELATIONS."""

    needs: tuple[str, ...] = ()   # RelationSpec fields that must be set, besides the two frames

    def __init_subclass__(cls, name: str, **kwargs):
        super().__init_subclass__(**kwargs)
        RELATIONS.register(name)(cls())

    def place(self, scene: Scene, parent: ObjectInstance, child: ObjectInstance, rel: RelationSpec,
              rng: np.random.Generator) -> np.ndarray:
        """An oracle relation (4x4), drawn with `rng` where the kind leaves freedom."""
        raise NotImplementedError

    def line(self, parent: ObjectInstance, rel: RelationSpec) -> tuple[np.ndarray, np.ndarray]:
        """A point and a direction (not unit) of the line, in the parent's canonical frame, that the
        child frame's origin reaches (placement along it varies between demos)."""
        raise NotImplementedError

    def miss(self, parent: ObjectInstance, rel: RelationSpec, point: np.ndarray,
             axis: np.ndarray) -> tuple[float, float]:
        """For a placed child frame (origin `point`, unit `axis`, in the parent's canonical frame):
        its distance from the set of oracle placements and the cosine of the angle between `axis`
        and the axis those give it."""
        raise NotImplementedError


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
    """The child frame (pointing against the parent frame's axis) on the parent frame's axis, come
    down it to where the collision shapes first meet, plus `clearance`; random spin about it."""
    p_origin, p_axis = parent.frame(rel.parent_frame)
    c_origin, c_axis = child.frame(rel.child_frame)
    p_axis, c_axis = _unit(p_axis), _unit(c_axis)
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
            # overlap is not monotonic in h where the child is shorter along the axis than -lo and
            # the parent thin there (a bowl under a container's floor is clear of it): the first
            # overlap coming down from hi, in 1 mm steps, bounds the search; lo itself where the
            # child passes the parent without touching it
            step = 0.001
            touch = next((h for h in np.arange(hi - step, lo, -step) if overlaps(h)), None)
            lo, hi = (lo, lo) if touch is None else (touch, touch + step)
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if overlaps(mid) else (lo, mid)
    finally:
        scene.remove(cb)
        scene.remove(pb)
    return pose_at(hi + rel.clearance)


class Hang(RelationKind, name="hang"):
    """The child's frame (a handle's hole) threaded on the parent's peg, from `parent_base_frame`
    to `parent_frame`, somewhere in the `along` range of it, either way through."""

    needs = ("parent_base_frame",)

    def place(self, scene, parent, child, rel, rng):
        return hang_relation(parent, child, rel, rng)

    @staticmethod
    def _peg(parent, rel) -> tuple[np.ndarray, np.ndarray]:
        return parent.frame(rel.parent_base_frame)[0], parent.frame(rel.parent_frame)[0]

    def line(self, parent, rel):
        base, tip = self._peg(parent, rel)
        return tip, tip - base

    def miss(self, parent, rel, point, axis):
        base, tip = self._peg(parent, rel)
        span = tip - base
        length = float(np.linalg.norm(span))
        d = span / length
        lo, hi = rel.along
        s = float(np.clip((point - base).dot(d), lo * length, hi * length))
        return float(np.linalg.norm(point - (base + s * d))), abs(float(axis.dot(d)))


class RestOn(RelationKind, name="rest_on"):
    """The child's frame brought down the parent frame's axis, its own axis against it, to where
    the two first meet (`clearance` above it), at any spin about the axis."""

    def place(self, scene, parent, child, rel, rng):
        return rest_on_relation(scene, parent, child, rel, rng)

    def line(self, parent, rel):
        return parent.frame(rel.parent_frame)

    def miss(self, parent, rel, point, axis):
        origin, p_axis = parent.frame(rel.parent_frame)
        d = p_axis / np.linalg.norm(p_axis)
        v = point - origin
        return float(np.linalg.norm(v - v.dot(d) * d)), float(-axis.dot(d))

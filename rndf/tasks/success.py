"""The physics success check shared by demonstrations and evaluation.

The parent is a fixed body at its pose; the child is released at its (predicted or demonstrated)
pose and physics runs for a fixed number of steps. Success needs every criterion:

- contact: after settling, the child touches the parent and not the table (a mug fallen off the
  peg and lying against the rack's base touches the rack too, but the rack does not hold it);
- upright (bowl, bottle): the child's z axis within `upright_deg` of world up after settling;
- no_penetration: at the released pose the two collision shapes overlap by at most
  `max_penetration`, and with the parent turned upside down in the air and the child put back at
  the same relative pose, the child falls away (an interlocked, sunk child stays attached);
- in_place: the settled child is where the task puts it (`success.placement`,
  `rndf.tasks.placement`): the peg through the mug's handle, the bowl on the mug's rim, the bottle
  inside the container; true where the task names no placement;
- no_distractor_contact: with other objects on the table (`obstacles`, an evaluation's
  distractors), the settled child touches none of them; true without them.

The supplementary's own rule (A5) is contact, upright and the child falling away with the parent
turned over (`spec_success` in the record); success here asks for all four criteria.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import make_pose
from rndf.objects.instance import ObjectInstance
from rndf.sim.scene import Scene
from rndf.tasks.placement import check_placement
from rndf.tasks.spec import RelationSpec, SuccessSpec

CRITERIA = ("contact", "upright", "no_penetration", "in_place", "no_distractor_contact")
# the rule before the placement criterion: what the committed runs without `in_place` were judged by
HELD_CRITERIA = ("contact", "upright", "no_penetration")


@dataclass
class SuccessResult:
    contact: bool
    upright: bool
    no_penetration: bool
    in_place: bool
    upright_angle_deg: float
    penetration_m: float
    fell_away: bool
    touches_parent: bool
    touches_table: bool
    placed_child_pose: list      # where the child was released (world)
    final_child_pose: list       # where it settled
    placement: dict              # what the placement check measured
    no_distractor_contact: bool = True
    touched_distractors: int = 0     # how many of the obstacles the settled child touches

    @property
    def success(self) -> bool:
        return all(getattr(self, c) for c in CRITERIA)

    @property
    def spec_success(self) -> bool:
        """The supplementary's criteria alone (contact, upright, falls away with the parent turned over)."""
        return bool(self.contact and self.upright and self.fell_away)

    def to_dict(self) -> dict:
        return {**asdict(self), "success": self.success, "spec_success": self.spec_success}


def flipped(pose: np.ndarray, centre_local: np.ndarray, lift: float) -> np.ndarray:
    """`pose` turned upside down (180 degrees about world x through its centre) and raised."""
    centre = pose[:3, :3] @ centre_local + pose[:3, 3]
    flip = make_pose(np.diag([1.0, -1.0, -1.0]))
    to_centre, back = make_pose(None, -centre), make_pose(None, centre + np.array([0.0, 0.0, lift]))
    return back @ flip @ to_centre @ pose


def _run(scene: Scene, n: int, phase: str, pb: int, cb: int, trace, every: int) -> None:
    """Step physics n times; with `trace`, report the poses at step 0, every `every` and the last."""
    if trace is None:
        scene.step(n)
        return
    dt = float(scene.cfg["physics"]["time_step"])
    trace(phase, 0, dt, scene.pose(pb), scene.pose(cb))
    done = 0
    while done < n:
        k = min(every, n - done)
        scene.step(k)
        done += k
        trace(phase, done, dt, scene.pose(pb), scene.pose(cb))


def check_success(scene: Scene, parent: ObjectInstance, child: ObjectInstance, parent_pose: np.ndarray,
                  child_pose: np.ndarray, spec: SuccessSpec, max_penetration: float = 0.005,
                  trace=None, trace_every: int = 10, relation: RelationSpec | None = None,
                  obstacles: Sequence = ()) -> SuccessResult:
    """Run the check in `scene` (bodies are added and removed again); poses are 4x4 world poses.
    `relation` (the task's frames) is needed where `spec.placement` names a placement check.

    `trace(phase, step, dt, parent_pose, child_pose)`, when given, sees the bodies during the
    settle (phase "settle") and the upside-down check ("upside_down") every `trace_every` steps;
    it does not change the physics. `obstacles`: (instance, pose) of fixed objects on the table
    during the settle (an evaluation's distractors)."""
    if spec.placement is not None and relation is None:
        raise RndfError(f"success.placement={spec.placement} needs the task's relation frames (relation=)")
    pb = scene.add_object(parent, parent_pose, fixed=True)
    others = [scene.add_object(inst, pose, fixed=True) for inst, pose in obstacles]
    cb = scene.add_object(child, child_pose, fixed=False)
    try:
        scene.step(1)   # contact queries reflect the last step
        scene.set_pose(cb, child_pose)
        depth = scene.penetration(pb, cb)
        _run(scene, spec.settle_steps, "settle", pb, cb, trace, trace_every)
        touches_parent = scene.touching(pb, cb, spec.contact_margin)
        touches_table = scene.table_id is not None and scene.touching(cb, scene.table_id, spec.contact_margin)
        touched = sum(scene.touching(cb, ob, spec.contact_margin) for ob in others)
        for ob in others:      # the upside-down check is of the parent and the child alone
            scene.remove(ob)
        others = []
        final = scene.pose(cb)
        angle = float(np.degrees(np.arccos(np.clip(final[2, 2], -1.0, 1.0))))
        upright = spec.upright_deg is None or angle <= spec.upright_deg

        lo, hi = (np.asarray(b, float) for b in parent.meta["bounds"])
        clo, chi = (np.asarray(b, float) for b in child.meta["bounds"])
        # high enough that the child, fallen onto the table, is clear of the parent by `lift`
        lift = spec.lift + float(np.linalg.norm(hi - lo) + np.linalg.norm(chi - clo))
        parent_flipped = flipped(parent_pose, (lo + hi) / 2, lift)
        scene.set_pose(pb, parent_flipped)
        # a fresh child body: teleporting both bodies together keeps their cached contact manifold
        # (world normals, warm-started impulses), which would hold the child up against gravity
        scene.remove(cb)
        cb = scene.add_object(child, parent_flipped @ np.linalg.inv(parent_pose) @ child_pose)
        _run(scene, spec.flip_steps, "upside_down", pb, cb, trace, trace_every)
        fell_away = not scene.touching(pb, cb, 0.0)
    finally:
        for body in (cb, pb, *others):
            scene.remove(body)
    placed = (check_placement(spec.placement, relation, parent, child, parent_pose, final)
              if spec.placement is not None else None)
    return SuccessResult(contact=bool(touches_parent and not touches_table), upright=bool(upright),
                         no_penetration=bool(fell_away and depth <= max_penetration),
                         in_place=True if placed is None else placed.in_place,
                         upright_angle_deg=angle, penetration_m=float(depth), fell_away=bool(fell_away),
                         touches_parent=bool(touches_parent), touches_table=bool(touches_table),
                         placed_child_pose=np.asarray(child_pose, float).tolist(), final_child_pose=final.tolist(),
                         placement={} if placed is None else placed.detail,
                         no_distractor_contact=touched == 0, touched_distractors=int(touched))

"""Pick and place with the Panda in the physics (supp. A4): grasp the child, carry it along a
collision-free path and release it at `T_place = T_B T_grasp` through an approach waypoint.

    rollout = Rollout()
    held = pick(panda, child_body, grasps, obstacles, rollout)          # or ExecutionFailed
    place(panda, held, T_B @ held.grasp, approach, obstacles, rollout)

Every motion between two waypoints is either planned (OMPL, `rndf.robot.planner`) or, for the
short approach and retreat moves, a straight joint-space line whose configurations are each
checked. A grasp candidate whose pre-grasp, grasp or path is infeasible gives way to the next one
(the retries of the paper's system); the failure modes are `planning` (no candidate or no place
motion works), `grasp` (the fingers closed on nothing, or the child stayed on the table) and
`dropped` (the child slipped out of the hand on the way).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pybullet as p

from rndf.errors import RndfError
from rndf.geometry import make_pose, pos_quat_to_pose
from rndf.robot.execute import Rollout, follow, grip
from rndf.robot.panda import FINGER_OPEN, Panda, Unreachable
from rndf.robot.planner import PlanningFailed, _in_fork, path_is_free, plan_joint_path

CLOSED_ON_NOTHING = 0.001        # metres per finger: closed this far, the fingers hold nothing


class ExecutionFailed(RndfError):
    """The robot could not carry out the placement; `mode` is planning, grasp or dropped."""

    def __init__(self, mode: str, message: str):
        super().__init__(f"{mode}: {message}")
        self.mode = mode


@dataclass
class Held:
    """A child in the hand: its body, the hand pose it was grasped at, and its pose in the hand then."""
    body: int
    grasp: np.ndarray                # 4x4 world hand pose at the grasp
    in_hand: np.ndarray              # 4x4 child's base (centre of mass) frame in the hand frame, after closing
    candidate: int = 0               # which grasp candidate worked
    tried: list = field(default_factory=list)   # why the ones before it did not


def _ik(panda: Panda, target: np.ndarray, obstacles, attached=(), mounted_on=None, near=None) -> np.ndarray:
    """`Panda.ik` in a forked copy of this process: its restarts and collision queries pose the arm
    (and any held body) elsewhere, which would disturb the contacts of a live grasp."""
    return _in_fork(lambda: panda.ik(target, obstacles, attached, mounted_on, near=near))


def _straight(panda: Panda, q_from: np.ndarray, target: np.ndarray, obstacles, attached=(), mounted_on=None
              ) -> np.ndarray:
    """Joint angles at `target` near `q_from` whose straight joint-space line from there is free
    (found in a forked process, as `_ik`)."""
    def solve():
        q = panda.ik(target, obstacles, attached, mounted_on, near=q_from)
        if not path_is_free(panda, np.stack([q_from, q]), obstacles, attached, mounted_on):
            raise PlanningFailed("the straight move to it collides")
        return q
    return _in_fork(solve)


def _world_shift(pose: np.ndarray, offset) -> np.ndarray:
    return make_pose(None, np.asarray(offset, float)) @ pose


def _relative(panda: Panda, body: int) -> np.ndarray:
    """The body's PyBullet base frame (at its centre of mass, as `Panda.in_collision` poses held
    bodies) in the hand frame."""
    pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=panda.client)
    return np.linalg.solve(panda.ee_pose(), pos_quat_to_pose(pos, quat))


def pick(panda: Panda, child: int, grasps: Sequence[np.ndarray], obstacles: Sequence[int], rollout: Rollout,
         ) -> Held:
    """Grasp the child (body `child`) at the first of the world hand poses `grasps` the arm can
    reach and plan to, and lift it by `RobotSettings.lift`; `ExecutionFailed` otherwise."""
    s, scene = panda.s, panda.scene
    table = scene.table_id
    fixed = [b for b in obstacles if b != child]
    tried = []
    for k, T in enumerate(grasps):
        T = np.asarray(T, float)
        pre = T @ make_pose(None, [0.0, 0.0, -s.pre_grasp])
        try:
            q_pre = _ik(panda, pre, [*fixed, child], mounted_on=table)
            q_at = _straight(panda, q_pre, T, fixed, mounted_on=table)
            path = plan_joint_path(panda, panda.joints(), q_pre, [*fixed, child], mounted_on=table)
        except (Unreachable, PlanningFailed) as exc:
            tried.append(f"grasp {k}: {exc}")
            continue
        break
    else:
        raise ExecutionFailed("planning", f"no grasp of {len(grasps)} reachable ({'; '.join(tried)})")
    start_z = scene.pose(child)[2, 3]
    for waypoints in (path, np.stack([q_pre, q_at])):
        part, _ = follow(panda, waypoints, hold_fingers=FINGER_OPEN)
        rollout.extend(part)
    rollout.extend(grip(panda, close=True))
    if panda.fingers() < CLOSED_ON_NOTHING:
        raise ExecutionFailed("grasp", "the fingers closed on nothing")
    in_hand = _relative(panda, child)
    try:
        # the hand alone: the child leaves the table it stands on along this move
        q_lift = _straight(panda, q_at, _world_shift(T, [0.0, 0.0, s.lift]), fixed, mounted_on=table)
    except (Unreachable, PlanningFailed) as exc:
        raise ExecutionFailed("planning", f"cannot lift the grasped child ({exc})") from None
    part, _ = follow(panda, np.stack([q_at, q_lift]), hold_fingers=0.0)
    rollout.extend(part)
    if scene.pose(child)[2, 3] - start_z < 0.5 * s.lift:
        raise ExecutionFailed("grasp", f"the child rose {100 * (scene.pose(child)[2, 3] - start_z):.1f} cm "
                                       f"of the hand's {100 * s.lift:.0f}")
    return Held(child, T, in_hand, k, tried)


def placeable(panda: Panda, hands: Sequence[np.ndarray], approach: np.ndarray, obstacles: Sequence[int]) -> list[bool]:
    """For each world hand pose at the placement, whether the arm reaches it and its approach waypoint
    (`approach`, a world offset) without the hand touching the obstacles: the grasps worth picking with."""
    out = []
    for T in hands:
        try:
            q = _ik(panda, _world_shift(np.asarray(T, float), approach), obstacles, mounted_on=panda.scene.table_id)
            _straight(panda, q, np.asarray(T, float), obstacles, mounted_on=panda.scene.table_id)
            out.append(True)
        except (Unreachable, PlanningFailed):
            out.append(False)
    return out


def check_held(panda: Panda, held: Held, what: str) -> None:
    """`ExecutionFailed("dropped")` when the child has moved in the hand by more than `drop_tolerance`."""
    now = _relative(panda, held.body)
    moved = float(np.linalg.norm(now[:3, 3] - held.in_hand[:3, 3]))
    if moved > panda.s.drop_tolerance or panda.fingers() < CLOSED_ON_NOTHING:
        raise ExecutionFailed("dropped", f"the child moved {100 * moved:.1f} cm in the hand {what}")


def hold_still(panda: Panda, held: Held, steps: int, rollout: Rollout) -> None:
    """Hold the arm where it is for `steps` physics steps (the grasp test's 2 s), fingers squeezing."""
    part, _ = follow(panda, np.stack([panda.joints(), panda.joints()]), hold_fingers=0.0, settle_steps=steps)
    rollout.extend(part)
    check_held(panda, held, f"while held for {steps} steps")


def place(panda: Panda, held: Held, T_hand: np.ndarray, approach: np.ndarray, obstacles: Sequence[int],
          rollout: Rollout) -> None:
    """Carry the held child to the hand pose `T_hand` through the waypoint `approach` (world
    offset from it), open the fingers and retreat to the waypoint; `ExecutionFailed` when the
    placement cannot be planned or the child drops on the way."""
    table = panda.scene.table_id
    attached = [(held.body, held.in_hand)]
    pre = _world_shift(np.asarray(T_hand, float), approach)
    try:
        q_pre = _ik(panda, pre, obstacles, attached, mounted_on=table)
        # the last move ends with the child touching the parent: the hand alone is checked there
        q_at = _straight(panda, q_pre, T_hand, obstacles, mounted_on=table)
        path = plan_joint_path(panda, panda.joints(), q_pre, obstacles, attached, mounted_on=table)
    except (Unreachable, PlanningFailed) as exc:
        raise ExecutionFailed("planning", f"cannot place: {exc}") from None
    part, _ = follow(panda, path, hold_fingers=0.0)
    rollout.extend(part)
    check_held(panda, held, "on the way to the placement")
    part, _ = follow(panda, np.stack([q_pre, q_at]), hold_fingers=0.0)
    rollout.extend(part)
    rollout.extend(grip(panda, close=False))
    part, _ = follow(panda, np.stack([q_at, q_pre]), hold_fingers=FINGER_OPEN)
    rollout.extend(part)

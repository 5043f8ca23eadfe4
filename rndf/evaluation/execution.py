"""How a predicted placement is carried out before it is judged (`eval.execution`).

- `teleport` (the default, the paper's quantitative tables): the child is put at T_B and released.
- `robot`: the Panda grasps the child where it stands (grasps localised by the task's grasp target,
  `rndf.robot.grasp`), carries it to `T_place = T_B T_grasp` through the approach waypoint the demos
  annotate, releases it and withdraws; the same success check then judges where the child is.
- `grasp`: the grasp alone: grasp, lift and hold for `robot.hold_steps` (2 s); success is the child
  still in the hand.

A robot trial that fails before the release records its failure mode (`planning`, `grasp`,
`dropped`) in `TrialRecord.execution`; the child's upright pose is the only one the robot picks from
(eval.pose=upright).
"""

from __future__ import annotations

import time

import numpy as np
import pybullet as p

from rndf.errors import RndfError
from rndf.evaluation.records import Judgement

EXECUTIONS = ("teleport", "robot", "grasp")
EXECUTION_FAILURES = ("planning", "grasp", "dropped")
SETTLE_BEFORE_PICK = 60          # physics steps for the child to come to rest on the table first


class RobotExecution:
    """`execute(scene, task, setup, T_B, parent_points, child_points, seed, trace, trace_every,
    robot_trace)` -> (Judgement, what the robot did) for `eval.execution` robot or grasp;
    `robot_trace(joints, fingers, dt)` sees the whole motion (a recording's)."""

    def __init__(self, mode: str, grasps, ndf, grasp_settings, robot_settings):
        if mode not in ("robot", "grasp"):
            raise RndfError(f"RobotExecution runs eval.execution robot or grasp, not '{mode}'")
        self.mode, self.grasps, self.ndf, self.gs, self.rs = mode, grasps, ndf, grasp_settings, robot_settings

    def __call__(self, scene, task, setup, T_B, parent_points, child_points, seed: int, trace=None,
                 trace_every: int = 10, robot_trace=None) -> tuple[Judgement, dict]:
        from rndf.evaluation.relational import relation_errors
        from rndf.robot import Panda, Rollout
        from rndf.robot.grasp import grasp_error, localize_grasps
        from rndf.robot.pick_place import ExecutionFailed, hold_still, pick, place, placeable
        from rndf.tasks.success import check_success

        t0 = time.perf_counter()
        info: dict = {"mode": self.mode, "failed": None}
        rollout = Rollout()
        panda = Panda(scene, self.rs)
        pb = scene.add_object(setup.parent, setup.parent_pose, fixed=True)
        cb = scene.add_object(setup.child, setup.child_pose, fixed=False)
        released = None
        try:
            scene.step(SETTLE_BEFORE_PICK)
            child_at = scene.pose(cb)
            cand = localize_grasps(self.ndf, self.grasps, child_points, self.gs, seed, others=parent_points,
                                   table_z=scene.table_top)
            info.update(grasp_candidates=cand.poses.tolist(), grasp_scores=cand.scores.tolist(),
                        grasp_collision=cand.collision.tolist(), grasp_seconds=cand.seconds,
                        grasp_error=grasp_error(cand.poses[0], setup.child, child_at, self.grasps.rule))
            obstacles = [scene.table_id, pb]
            order = list(range(len(cand.poses)))
            if self.mode == "robot":     # grasps the placement can be reached with first, by score
                placed_child = np.asarray(T_B, float) @ setup.child_pose
                approach = placed_child[:3, :3] @ self.grasps.place_offset
                ok = placeable(panda, [np.asarray(T_B, float) @ G for G in cand.poses], approach, obstacles)
                order = [i for i in order if ok[i]] + [i for i in order if not ok[i]]
                info["placeable"] = [bool(ok[i]) for i in order]
            try:
                held = pick(panda, cb, cand.poses[order], obstacles, rollout)
                held.candidate = order[held.candidate]
                info.update(grasp_used=held.candidate, grasp_retries=held.tried)
                if self.mode == "grasp":
                    hold_still(panda, held, self.rs.hold_steps, rollout)
                else:
                    T_hand = np.asarray(T_B, float) @ held.grasp
                    place(panda, held, T_hand, approach, obstacles, rollout)
                    released = scene.pose(cb)
            except ExecutionFailed as exc:
                info.update(failed=exc.mode, failure=str(exc))
        finally:
            info.update(steps=len(rollout.joints), seconds=time.perf_counter() - t0)
            if robot_trace is not None and rollout.joints:
                dt = float(p.getPhysicsEngineParameters(physicsClientId=scene.client)["fixedTimeStep"])
                robot_trace(np.asarray(rollout.joints), np.asarray(rollout.fingers), dt)
            p.removeBody(panda.body, physicsClientId=scene.client)
            scene.remove(cb)
            scene.remove(pb)
        if info["failed"] is not None:
            return Judgement(), info
        if self.mode == "grasp":
            return Judgement(success=True, contact=True, upright=True, no_penetration=True, in_place=True), info
        # the same check as a teleported placement, from where the released child is now
        result = check_success(scene, setup.parent, setup.child, setup.parent_judged, released, task.success,
                               trace=trace, trace_every=trace_every, relation=task.relation,
                               obstacles=setup.distractors)
        return Judgement.from_result(result, relation_errors(task, setup, T_B)), info


def build_execution(cfg, task):
    """The `eval.execution` of a composed evaluate config: None for teleport, else a `RobotExecution`."""
    mode = str(cfg.eval.execution)
    if mode not in EXECUTIONS:
        raise RndfError(f"eval.execution must be one of {', '.join(EXECUTIONS)}, not '{mode}'")
    if mode == "teleport":
        return None
    if str(cfg.eval.pose) != "upright":
        raise RndfError(f"eval.execution={mode} picks the child from the table: it needs eval.pose=upright, "
                        f"not {cfg.eval.pose}")
    if task.grasp is None:
        raise RndfError(f"eval.execution={mode}: task {task.name} declares no grasp rule (conf/task/{task.name}.yaml)")
    from rndf.config_store import settings_of
    from rndf.models import load_ndf
    from rndf.robot.grasp import GraspTargets

    grasps = GraspTargets.load(cfg.eval.grasps, task=task.name)
    ndf = load_ndf(cfg.eval.child_checkpoint, category=task.child_ndf)
    return RobotExecution(mode, grasps, ndf, settings_of("grasp", cfg.eval.grasp), settings_of("robot", cfg.eval.robot))

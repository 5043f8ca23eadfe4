"""eval.execution: the robot's placement judged by the same check, its failure modes, its recording."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.evaluation.execution import RobotExecution, build_execution
from rndf.evaluation.failures import failure_mode
from rndf.evaluation.records import TrialRecord
from rndf.evaluation.relational import trial_setup
from rndf.objects.instance import list_instances
from rndf.recording import RolloutWriter
from rndf.recording.foxglove import read_mcap
from rndf.robot.grasp import GraspTargets, hand_query_points, rule_grasp
from rndf.settings import GraspSettings, RobotSettings
from rndf.tasks import load_task
from rndf.tasks.oracle import oracle_relation


def test_the_robot_places_a_bottle_in_a_container_that_the_check_then_judges(scene, objects_dir, monkeypatch):
    import rndf.robot.grasp as grasp

    task = load_task("bottle_in_container")
    rng = np.random.default_rng(4)
    setup = trial_setup(scene, "upright", list_instances(objects_dir / "container", "train"),
                        list_instances(objects_dir / "bottle", "train"), rng)
    T_B = setup.parent_pose @ oracle_relation(scene, setup.parent, setup.child, task.relation, rng) @ np.linalg.inv(
        setup.child_pose)
    # the NDF localisation replaced by the rule's grasps of the true instance (oracle grasps)
    rule = [setup.child_pose @ rule_grasp(setup.child, task.grasp, a) for a in task.grasp.azimuths_deg]
    monkeypatch.setattr(grasp, "localize_grasps", lambda *a, **k: grasp.GraspCandidates(
        np.array(rule), np.zeros(len(rule)), np.zeros(len(rule)), np.zeros(len(rule))))
    targets = GraspTargets(task.name, "bottle", task.grasp, hand_query_points(6, 0), np.zeros((2, 6, 4)),
                           np.zeros((2, 6)), None, np.array([0.0, 0.0, task.grasp.approach_distance]))
    seen = []
    execute = RobotExecution("robot", targets, None, GraspSettings(), RobotSettings())
    judged, info = execute(scene, task, setup, T_B, np.zeros((1, 3)), np.zeros((1, 3)), 0,
                           robot_trace=lambda j, f, dt: seen.append((len(j), len(f))))
    assert info["failed"] is None and info["grasp_used"] == 0, info.get("failure")
    assert judged.success and judged.in_place, judged
    assert seen == [(info["steps"], info["steps"])] and info["steps"] > 500
    # the same placement with fingers that close on nothing: a grasp failure, judged so
    beside = [r.copy() for r in rule]
    for r in beside:
        r[:3, 3] += [0.0, 0.0, 0.06]                         # 6 cm above the top: the fingers meet air
    monkeypatch.setattr(grasp, "localize_grasps", lambda *a, **k: grasp.GraspCandidates(
        np.array(beside), np.zeros(2), np.zeros(2), np.zeros(2)))
    judged, info = execute(scene, task, setup, T_B, np.zeros((1, 3)), np.zeros((1, 3)), 0)
    assert not judged.success and info["failed"] == "grasp"
    record = TrialRecord(trial=0, seed=0, judged=judged, execution=info)
    assert failure_mode(record.judged, None, None, record.execution) == "grasp"
    assert TrialRecord.from_json(json.loads(json.dumps(record.to_json()))).execution["failed"] == "grasp"
    assert "execution" not in TrialRecord(trial=0, seed=0).to_json()       # a teleported trial's record


def test_robot_execution_is_refused_where_it_cannot_run():
    from dataclasses import replace

    from omegaconf import OmegaConf

    from tests.conftest import compose_config

    cfg = compose_config("evaluate", ["eval.execution=robot", "eval.pose=arbitrary"])
    task = load_task("mug_on_rack")
    with pytest.raises(RndfError, match="needs eval.pose=upright"):
        build_execution(cfg, task)
    OmegaConf.update(cfg, "eval.execution", "fly")
    with pytest.raises(RndfError, match="eval.execution must be one of teleport, robot, grasp"):
        build_execution(cfg, task)
    OmegaConf.update(cfg, "eval.execution", "teleport")
    assert build_execution(cfg, task) is None
    OmegaConf.update(cfg, "eval.execution", "robot")
    OmegaConf.update(cfg, "eval.pose", "upright")
    with pytest.raises(RndfError, match="declares no grasp rule"):
        build_execution(cfg, replace(task, grasp=None))


def test_the_robot_motion_is_in_the_rollout_before_the_check(tmp_path):
    w = RolloutWriter(tmp_path / "t.mcap", {"trial": 0}, {"git_rev": "x"}, every=10)
    w.robot_trace(np.zeros((95, 7)) + np.arange(95)[:, None] * 0.01, np.full(95, 0.04), 1 / 240)
    w.sim_trace("settle", 0, 1 / 240, np.eye(4), np.eye(4))
    contents = read_mcap(w.close())
    joints = contents.messages["/robot/joints"]
    assert len(joints) == 10 and json.loads(joints[-1][1].message)["q"][0] == pytest.approx(0.9)
    settle_start = contents.messages["/child/pose"][0][0]
    assert settle_start > joints[-1][0]                      # the check starts after the motion
    phases = [m.message for _, m in contents.messages["/check/phase"]]
    assert phases == ["robot", "settle"]

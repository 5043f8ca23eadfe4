"""Grasps: the demonstration rule, the NDF grasp target, the A7 collision cost, and the physics of a
pick (a lifted and held child; fingers closing on nothing; a child let go)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from rndf.errors import RndfError
from rndf.geometry import make_pose, transform_points, yaw_rotation
from rndf.objects.instance import list_instances
from rndf.robot import Panda, Rollout
from rndf.robot.execute import grip
from rndf.robot.grasp import (GraspRule, GraspTargets, build_grasp_targets, collision_share, hand_query_points,
                              rule_grasp)
from rndf.robot.pick_place import ExecutionFailed, hold_still, pick
from rndf.tasks import load_task


@pytest.mark.parametrize("task", ["mug_on_rack", "bowl_on_mug", "bottle_in_container"])
def test_the_rule_grasp_closes_the_fingers_on_the_child_from_above(objects_dir, task):
    rule = load_task(task).grasp
    for inst, azimuth in ((i, a) for i in list_instances(objects_dir / load_task(task).child) for a in rule.azimuths_deg):
        T = rule_grasp(inst, rule, azimuth)
        mesh = trimesh.load(inst.visual_path, force="mesh", process=False)
        assert mesh.contains(T[:3, 3][None])[0], inst.name          # between the walls, in the solid
        assert np.degrees(np.arccos(-T[2, 2])) <= 15.0 + 1e-6      # pointing down (tilted with a bowl's wall)
        top = inst.frame(rule.frame)[0][2]
        assert top - T[2, 3] == pytest.approx(rule.depth, abs=1e-9)
        # the fingers (4 cm either side of the centre along y) are outside the solid, open
        assert not mesh.contains(transform_points(T, np.array([[0, 0.04, 0], [0, -0.04, 0]]))).any()


def test_a_rule_that_asks_for_more_than_the_fingers_open_is_refused(objects_dir):
    bowl = list_instances(objects_dir / "bowl")[0]
    with pytest.raises(RndfError, match="wider than the Panda's fingers"):
        rule_grasp(bowl, GraspRule(kind="axis_pinch", frame="rim", depth=0.01))     # across the whole bowl


@pytest.fixture()
def table_scene(scene_cfg):
    from rndf.sim import Scene

    with Scene(scene_cfg) as scene:
        yield scene, Panda(scene)


@pytest.mark.parametrize("task", ["mug_on_rack", "bottle_in_container"])
def test_a_rule_grasp_lifts_the_child_and_holds_it_for_two_seconds(table_scene, objects_dir, task):
    scene, panda = table_scene
    spec = load_task(task)
    inst = list_instances(objects_dir / spec.child, "train")[0]
    body = scene.add_object(inst, make_pose(yaw_rotation(0.7), (0.5, 0.18, scene.table_top)), fixed=False)
    scene.step(60)
    rollout = Rollout()
    held = pick(panda, body, [scene.pose(body) @ rule_grasp(inst, spec.grasp)], [scene.table_id], rollout)
    hold_still(panda, held, panda.s.hold_steps, rollout)
    assert scene.pose(body)[2, 3] > scene.table_top + 0.8 * panda.s.lift
    assert len(rollout.joints) == len(rollout.fingers) > panda.s.hold_steps
    grip(panda, close=False)                                  # let go: it falls out of the hand
    with pytest.raises(ExecutionFailed, match="dropped"):
        hold_still(panda, held, 240, Rollout())


def test_fingers_closing_beside_the_child_fail_as_a_grasp_failure(table_scene, objects_dir):
    scene, panda = table_scene
    spec = load_task("bottle_in_container")
    inst = list_instances(objects_dir / "bottle", "train")[0]
    body = scene.add_object(inst, make_pose(np.eye(3), (0.5, 0.18, scene.table_top)), fixed=False)
    scene.step(60)
    beside = make_pose(None, [0.0, -0.12, 0.0]) @ scene.pose(body) @ rule_grasp(inst, spec.grasp)
    with pytest.raises(ExecutionFailed, match="grasp: the fingers closed on nothing"):
        pick(panda, body, [beside], [scene.table_id], Rollout())
    with pytest.raises(ExecutionFailed, match="planning: no grasp of 1 reachable"):
        pick(panda, body, [make_pose(None, [0.0, 0.0, -0.25]) @ beside], [scene.table_id], Rollout())   # in the table


def test_the_collision_cost_counts_hand_points_in_the_table_and_near_other_objects():
    down = make_pose(np.diag([1.0, -1.0, -1.0]), [0.5, 0.0, 1.2])
    assert collision_share(down[None], None, 1.0, 0.005)[0] == 0.0
    low = make_pose(down[:3, :3], [0.5, 0.0, 1.0])           # between the fingertips at the table top: the tips are in
    share = collision_share(low[None], None, 1.0, 0.005)[0]
    assert 0.0 < share < 0.5
    assert collision_share(make_pose(down[:3, :3], [0.5, 0.0, 0.85])[None], None, 1.0, 0.005)[0] == 1.0
    other = transform_points(down, np.array([[0.0, 0.05, -0.02]]))       # a point at a finger
    assert collision_share(down[None], other, None, 0.005)[0] > 0.0


def test_grasp_targets_round_trip_and_refuse_another_ndf(tmp_path, objects_dir, scene_cfg):
    from tests.conftest import bowl_on_mug_demos_and_ndfs

    from rndf.demos import read_demos
    from rndf.models import load_ndf
    from rndf.settings import NDFConfig

    bowl_on_mug_demos_and_ndfs(tmp_path, objects_dir, scene_cfg, NDFConfig(encoder_width=8, latent_dim=16,
                                                                             decoder_width=16, n_blocks=1, knn=8, frame_head=True))
    task = load_task("bowl_on_mug")
    ndf = load_ndf(tmp_path / "ndf_bowl.ckpt", category="bowl")
    demos = read_demos(tmp_path / "demos", task=task.name)
    targets = build_grasp_targets(task, ndf, demos, n_query=60, n_points=300, seed=3)
    A = len(task.grasp.azimuths_deg)
    assert targets.target.shape == (A, 60, ndf.descriptor_dim) and targets.frame_query.shape == (A, 2, 4, 4)
    assert np.allclose(targets.query, hand_query_points(60, 3))
    assert np.linalg.norm(targets.place_offset) == pytest.approx(task.grasp.approach_distance)
    # a bowl placed on a mug is approached from above: the offset is world up in each demo's placed frame
    for d in demos:
        assert np.allclose(d.child_final[:3, :3] @ targets.place_offset, [0, 0, task.grasp.approach_distance],
                           atol=1e-6)
    saved = dict(targets.meta)
    targets.meta["checkpoint_sha256"] = "0" * 64
    targets.save(tmp_path / "grasps.pt")
    back = GraspTargets.load(tmp_path / "grasps.pt", task="bowl_on_mug")
    assert back.rule == task.grasp and np.allclose(back.target, targets.target, atol=1e-6)
    with pytest.raises(RndfError, match="built with another bowl NDF"):
        back.check_model(ndf)
    with pytest.raises(RndfError, match="built for task 'bowl_on_mug'"):
        GraspTargets.load(tmp_path / "grasps.pt", task="mug_on_rack")
    targets.meta = saved
    from rndf.robot.grasp import GraspSettings, localize_grasps

    cloud = demos[0].child_start_cloud
    cand = localize_grasps(ndf, targets, cloud, GraspSettings(k=3, n_iters=5, random_inits=4), seed=0,
                           table_z=1.0)
    assert 1 <= len(cand.poses) <= 3 * A and np.all(np.diff(cand.scores) >= 0)
    assert np.allclose(cand.scores, cand.losses + cand.collision)

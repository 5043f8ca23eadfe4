"""The Panda in the scene: IK, collision-free planning around a rack, execution and a real grasp."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from rndf.geometry import make_pose
from rndf.objects.instance import list_instances
from rndf.robot import Panda, PlanningFailed, Unreachable, follow, grip, path_is_free, plan_joint_path

DOWN = Rotation.from_euler("x", np.pi).as_matrix()      # the hand pointing down, fingers along y


@pytest.fixture()
def world(scene_cfg, objects_dir):
    """A scene with the Panda at the table's edge and a procedural rack fixed at the table centre."""
    from rndf.sim import Scene

    with Scene(scene_cfg) as scene:
        panda = Panda(scene)
        rack = scene.add_object(list_instances(objects_dir / "rack", "train")[0],
                                make_pose(np.eye(3), [0.5, 0.0, scene.table_top]), fixed=True)
        yield scene, panda, [scene.table_id, rack]


def test_ik_reaches_a_reachable_pose_and_reports_an_unreachable_one(world):
    scene, panda, obstacles = world
    target = make_pose(DOWN, [0.45, 0.25, 1.15])
    q = panda.ik(target, obstacles, mounted_on=scene.table_id)
    reached = panda.ee_pose(q)
    assert panda.within_limits(q)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < panda.s.ik_position_tol
    assert np.degrees(Rotation.from_matrix(reached[:3, :3].T @ DOWN).magnitude()) < panda.s.ik_rotation_tol_deg
    assert not panda.in_collision(q, obstacles, mounted_on=scene.table_id)
    with pytest.raises(Unreachable, match="no Panda joint angles reach"):
        panda.ik(make_pose(DOWN, [1.6, 0.0, 1.2]))          # 1.6 m from the base: beyond the arm's reach
    with pytest.raises(Unreachable, match="collides"):
        panda.ik(make_pose(DOWN, [0.515, 0.0, 1.12]), obstacles, mounted_on=scene.table_id)   # inside the rack


def test_the_planner_goes_around_the_rack_and_refuses_a_goal_inside_it(world):
    scene, panda, obstacles = world
    start = panda.ik(make_pose(DOWN, [0.5, 0.2, 1.12]), obstacles, mounted_on=scene.table_id)
    goal = panda.ik(make_pose(DOWN, [0.5, -0.2, 1.12]), obstacles, mounted_on=scene.table_id)
    assert not path_is_free(panda, np.stack([start, goal]), obstacles, mounted_on=scene.table_id)   # straight: through it
    path = plan_joint_path(panda, start, goal, obstacles, mounted_on=scene.table_id, seed=3)
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert path_is_free(panda, path, obstacles, mounted_on=scene.table_id)
    assert np.array_equal(path, plan_joint_path(panda, start, goal, obstacles, mounted_on=scene.table_id, seed=3))
    inside = panda.ik(make_pose(DOWN, [0.515, 0.0, 1.12]))      # reachable, but in the rack's post
    with pytest.raises(PlanningFailed, match="goal configuration collides"):
        plan_joint_path(panda, start, inside, obstacles, mounted_on=scene.table_id)


def test_a_grasped_box_is_lifted_held_and_dropped_when_the_hand_opens(world):
    scene, panda, obstacles = world
    c = scene.client
    box = p.createMultiBody(0.1, p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02, 0.02, 0.04], physicsClientId=c),
                            -1, [0.45, 0.25, scene.table_top + 0.04], physicsClientId=c)
    p.changeDynamics(box, -1, lateralFriction=1.0, physicsClientId=c)
    above = panda.ik(make_pose(DOWN, [0.45, 0.25, 1.2]), obstacles + [box], mounted_on=scene.table_id)
    at = panda.ik(make_pose(DOWN, [0.45, 0.25, 1.05]), obstacles, mounted_on=scene.table_id)
    rollout, settled = follow(panda, plan_joint_path(panda, panda.joints(), above, obstacles + [box],
                                                     mounted_on=scene.table_id), hold_fingers=0.04)
    assert settled and np.linalg.norm(panda.ee_pose()[:3, 3] - [0.45, 0.25, 1.2]) < 0.01
    assert len(rollout.joints) == len(rollout.fingers) > 0
    follow(panda, np.stack([above, at]), hold_fingers=0.04)
    grip(panda, close=True)
    assert 0.005 < panda.fingers() < 0.03                      # stopped by the box (4 cm wide), not closed
    follow(panda, np.stack([at, above]), hold_fingers=0.0)
    for _ in range(480):                                        # held for 2 s
        p.stepSimulation(physicsClientId=c)
    assert p.getBasePositionAndOrientation(box, physicsClientId=c)[0][2] > scene.table_top + 0.15
    grip(panda, close=False)
    for _ in range(240):
        p.stepSimulation(physicsClientId=c)
    assert p.getBasePositionAndOrientation(box, physicsClientId=c)[0][2] < scene.table_top + 0.05

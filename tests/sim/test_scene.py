"""Objects load at poses, settle under fixed-step physics, and report contacts."""

from __future__ import annotations

import numpy as np

from rndf.geometry import make_pose, random_rotation
from rndf.objects.instance import list_instances
from rndf.sim import Scene, cameras_from_config


def _settle(scene_cfg, inst):
    with Scene(scene_cfg) as scene:
        body = scene.add_object(inst, make_pose(translation=(0.5, 0.0, scene.table_top + 0.02)))
        scene.step(480)
        return scene.pose(body), len(scene.contacts(body, scene.table_id))


def test_mug_settles_upright_on_the_table_deterministically(scene_cfg, objects_dir):
    inst = list_instances(objects_dir / "mug")[0]
    pose_a, n_contacts = _settle(scene_cfg, inst)
    pose_b, _ = _settle(scene_cfg, inst)
    assert np.array_equal(pose_a, pose_b), "fixed-step physics is reproducible"
    assert n_contacts > 0
    assert abs(pose_a[2, 3] - scene_cfg["table"]["top_height"]) < 0.003
    assert pose_a[2, 2] > np.cos(np.deg2rad(2)), "still upright"


def test_fixed_body_holds_an_arbitrary_pose(scene_cfg, objects_dir):
    inst = list_instances(objects_dir / "bottle")[0]
    pose = make_pose(random_rotation(np.random.default_rng(0)), (0.5, 0.1, 1.3))
    with Scene(scene_cfg) as scene:
        body = scene.add_object(inst, pose, fixed=True)
        scene.step(240)
        assert np.allclose(scene.pose(body), pose, atol=1e-6)
        assert not scene.touching(body, scene.table_id)


def test_contact_queries_see_touching_and_apart(scene_cfg, objects_dir):
    mug = list_instances(objects_dir / "mug")[0]
    bowl = list_instances(objects_dir / "bowl")[0]
    with Scene(scene_cfg) as scene:
        top = scene.table_top
        a = scene.add_object(mug, make_pose(translation=(0.5, 0.0, top)), fixed=True)
        b = scene.add_object(bowl, make_pose(translation=(0.5, 0.3, top)), fixed=True)
        assert scene.touching(a, scene.table_id, margin=0.002)
        assert not scene.touching(a, b, margin=0.01)
        scene.set_pose(b, make_pose(translation=(0.5, 0.0, top + mug.meta["bounds"][1][2] - 0.01)))
        assert scene.penetration(a, b) > 0.001


def test_observe_segments_each_body(scene_cfg, objects_dir):
    mug = list_instances(objects_dir / "mug")[0]
    rack = list_instances(objects_dir / "rack")[0]
    with Scene(scene_cfg) as scene:
        top = scene.table_top
        a = scene.add_object(mug, make_pose(translation=(0.45, -0.1, top)), fixed=True)
        b = scene.add_object(rack, make_pose(translation=(0.55, 0.12, top)), fixed=True)
        clouds = scene.observe(cameras_from_config(scene_cfg["cameras"]), [a, b],
                               max_dist_from_mean=scene_cfg["max_dist_from_mean"])
    assert len(clouds[a]) > 1000 and len(clouds[b]) > 1000
    assert np.linalg.norm(clouds[a][:, :2].mean(0) - [0.45, -0.1]) < 0.03
    assert clouds[b][:, 2].max() > top + 0.2, "the rack's pole is seen"

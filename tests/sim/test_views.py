"""Depth views: metric depth from PyBullet's buffer, and the free space told from an object's inside."""

from __future__ import annotations

import numpy as np
import trimesh

from rndf.config_store import to_plain
from rndf.geometry import make_pose, transform_points
from rndf.objects.instance import list_instances
from rndf.sim import Scene, cameras_from_config


def _bottle_views(scene_cfg, objects_dir):
    inst = list_instances(objects_dir / "bottle")[0]
    with Scene(scene_cfg) as scene:
        pose = make_pose(None, (0.5, 0.05, scene.table_top))
        body = scene.add_object(inst, pose, fixed=True)
        clouds, views = scene.observe_views(cameras_from_config(scene_cfg["cameras"]), [body], names={body: "bottle"})
    return inst, pose, clouds[body], views


def test_depth_is_metric_and_the_cloud_projects_onto_it(scene_cfg, objects_dir):
    _, _, cloud, views = _bottle_views(scene_cfg, objects_dir)
    for k in range(len(views.cameras)):
        row, col, z = views.project(k, cloud)
        seen = (row >= 0) & (views.labels[k, np.maximum(row, 0), np.maximum(col, 0)] == views.roles["bottle"])
        d = views.depth[k, row[seen], col[seen]]
        # this camera's own points lie on its depth image; no point of the object is seen through
        assert np.mean(np.abs(d - z[seen]) < 1e-6) > 0.15
        assert np.mean(d <= z[seen] + 0.005) > 0.95   # pixels are ~2 mm wide: grazing views blur depth
    assert np.isinf(views.depth).any() and (views.labels == -2).any(), "sky pixels: nothing hit"


def test_inside_tells_the_solid_from_the_free_space_around_it(scene_cfg, objects_dir):
    inst, pose, _, views = _bottle_views(scene_cfg, objects_dir)
    mesh = trimesh.load(inst.visual_path, force="mesh")
    pts, faces = trimesh.sample.sample_surface(mesh, 3000, seed=0)
    normals = mesh.face_normals[faces]
    rng = np.random.default_rng(0)
    inner = pts - normals * rng.uniform(0.003, 0.008, (len(pts), 1))
    outer = pts + normals * rng.uniform(0.005, 0.015, (len(pts), 1))
    inner = inner[mesh.contains(inner)]
    outer = outer[~mesh.contains(outer) & (outer[:, 2] > 0.005)]     # above the table
    assert views.inside(transform_points(pose, inner), "bottle").mean() > 0.9
    assert views.inside(transform_points(pose, outer), "bottle").mean() < 0.05


def test_the_one_camera_scene_sees_a_partial_cloud(scene_cfg, objects_dir):
    from scipy.spatial import cKDTree

    from tests.conftest import compose_config

    one = to_plain(compose_config("evaluate", ["scene=one_camera"]).scene)
    assert one["cameras"]["yaws_deg"] == [20.0] and one["table"] == scene_cfg["table"]
    _, _, four_cloud, _ = _bottle_views(scene_cfg, objects_dir)
    _, _, one_cloud, views = _bottle_views(one, objects_dir)
    assert len(views.cameras) == 1 and 0.1 * len(four_cloud) < len(one_cloud) < 0.6 * len(four_cloud)
    # the one view's points are points of the object the four see, on its camera's side
    assert np.percentile(cKDTree(four_cloud).query(one_cloud)[0], 95) < 0.003
    centre = four_cloud.mean(0)
    facing = (one_cloud - centre)[:, :2] @ (views.cameras[0].position - centre)[:2]   # in the table plane
    assert np.mean(facing > 0) > 0.8

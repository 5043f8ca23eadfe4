"""Segmentation of an unsegmented scene: the table plane goes, each object is one cluster; roles
are assigned from the localisation losses."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.geometry import make_pose, yaw_rotation
from rndf.perception.roles import assign_roles
from rndf.perception.segment import SegmentationConfig, segment_scene


def _scene_cloud(scene, objects_dir, names_xy):
    from rndf.objects.instance import list_instances
    from rndf.sim.cameras import cameras_from_config

    x0, y0 = scene.cfg["table"]["center"]
    bodies = {}
    for (category, dx, dy) in names_xy:
        inst = list_instances(objects_dir / category, "val")[0]
        pose = make_pose(yaw_rotation(0.7 * len(bodies)), (x0 + dx, y0 + dy, scene.table_top))
        bodies[scene.add_object(inst, pose, fixed=True)] = category
    try:
        cloud = scene.observe_scene(cameras_from_config(scene.cfg["cameras"]))
        points, labels = cloud.points, cloud.bodies
    finally:
        for b in bodies:
            scene.remove(b)
    return points, labels, bodies


def test_each_object_on_the_table_is_one_cluster_and_the_table_is_gone(scene, objects_dir):
    layout = [("rack", 0.0, -0.1), ("mug", 0.0, 0.18), ("bowl", -0.2, 0.05), ("bottle", 0.2, 0.05)]
    points, labels, bodies = _scene_cloud(scene, objects_dir, layout)
    assert (labels == scene.table_id).sum() > 1000    # the table is in the scene cloud
    x0, y0 = scene.cfg["table"]["center"]
    seg = segment_scene(points, SegmentationConfig(), seed=0, centre=(x0, y0))
    assert abs(seg.plane[2]) > 0.999 and abs(-seg.plane[3] - scene.table_top) < 0.003
    assert len(seg.clusters) == len(bodies), seg.counts
    found = set()
    for idx in seg.indices:
        owner, n = np.unique(labels[idx], return_counts=True)
        body = int(owner[np.argmax(n)])
        assert body in bodies and n.max() / len(idx) > 0.98, (bodies.get(body), n.max() / len(idx))
        # nearly all of the object's own points are in its cluster (its base at the table goes with the table)
        assert n.max() / (labels == body).sum() > 0.9, bodies[body]
        found.add(body)
    assert found == set(bodies)
    again = segment_scene(points, SegmentationConfig(), seed=0, centre=(x0, y0))
    assert all(np.array_equal(a, b) for a, b in zip(seg.indices, again.indices))


def test_a_scene_without_a_level_table_is_a_clear_error():
    rng = np.random.default_rng(0)
    wall = np.c_[rng.normal(0, 0.0005, 5000), rng.uniform(-0.3, 0.3, (5000, 2))]
    with pytest.raises(RndfError, match="largest plane is tilted 90 degrees"):
        segment_scene(wall, SegmentationConfig(), seed=0)


def test_roles_go_to_the_clusters_each_role_explains_best_each_its_own():
    # the child explains cluster 0 best but the parent explains it better relative to its others
    losses = np.array([[0.01, 0.05, 0.06],
                       [0.02, 0.03, 0.09]])
    assert assign_roles(losses) == {"parent": 0, "child": 1}
    assert assign_roles(np.array([[0.5, 0.1], [0.2, 0.3]])) == {"parent": 1, "child": 0}
    with pytest.raises(RndfError, match="found 1 object"):
        assign_roles(np.array([[0.1], [0.2]]))

"""Local registration of a query frame: a demo patch placed by a frame that misses by about a
centimetre is registered back onto the observed cloud; limits and bad input are clear."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.geometry import make_pose, transform_points, yaw_rotation
from rndf.inference.local_registration import (DemoPatches, LocalRegistrationSettings, build_patches,
                                               refine_frame, refine_relation)
from rndf.objects.instance import list_instances
from rndf.sim import cameras_from_config


def _observed(scene, inst, pose):
    body = scene.add_object(inst, pose, fixed=True)
    clouds = scene.observe(cameras_from_config(scene.cfg["cameras"]), [body],
                           max_dist_from_mean=scene.cfg["max_dist_from_mean"])
    scene.remove(body)
    return clouds[body]


def _rim_frame(inst, pose):
    """A query frame at the mug's rim centre (rotated with the mug)."""
    origin, _ = inst.frame("rim")
    return pose @ make_pose(None, origin)


def _patch(cloud, frame, radius=0.05):
    local = transform_points(np.linalg.inv(frame), cloud)
    return local[np.linalg.norm(local, axis=1) <= radius]


def _turn(deg, axis=(1.0, 0.0, 0.0)):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.radians(deg) * np.asarray(axis) / np.linalg.norm(axis)).as_matrix()


@pytest.fixture(scope="module")
def mugs(objects_dir, scene):
    """Two mugs observed upright at different yaws and places, their rim frames, and a patch of the first."""
    a, b = list_instances(objects_dir / "mug")[:2]
    top = scene.table_top
    pa = make_pose(yaw_rotation(0.4), (0.45, -0.05, top))
    pb = make_pose(yaw_rotation(2.1), (0.55, 0.1, top))
    cloud_a, cloud_b = _observed(scene, a, pa), _observed(scene, b, pb)
    frame_a = _rim_frame(a, pa)
    return SimpleNamespace(a=a, b=b, pa=pa, pb=pb, cloud_a=cloud_a, cloud_b=cloud_b, frame_a=frame_a,
                           frame_b=_rim_frame(b, pb), frame_a_again=_rim_frame(a, pb),
                           patch=_patch(cloud_a, frame_a))


def _off(frame, shift, deg):
    """The frame moved by `shift` (world) and turned by `deg` about a horizontal axis through its origin."""
    out = frame.copy()
    out[:3, :3] = _turn(deg) @ frame[:3, :3]
    out[:3, 3] = frame[:3, 3] + np.asarray(shift)
    return out


@pytest.mark.parametrize("dof, deg, tol", [("translation", 0.0, 0.0015), ("rigid", 6.0, 0.003)])
def test_same_instance_frame_is_recovered(mugs, scene, dof, deg, tol):
    """The first mug observed again in another pose: a frame 1.2 cm off (and, for rigid ICP, 6
    degrees) comes back to within a few millimetres."""
    cloud = _observed(scene, mugs.a, mugs.pb)
    start = _off(mugs.frame_a_again, (0.008, -0.006, 0.006), deg)
    r = refine_frame(start, cloud, [mugs.patch], LocalRegistrationSettings(dof=dof))
    assert r.accepted, r.reason
    before = np.linalg.norm(start[:3, 3] - mugs.frame_a_again[:3, 3])
    after = np.linalg.norm(r.pose[:3, 3] - mugs.frame_a_again[:3, 3])
    assert before > 0.011 and after < tol, (before, after)
    if dof == "translation":
        assert np.array_equal(r.pose[:3, :3], start[:3, :3])


def test_another_instance_rim_is_centred(mugs):
    """The first mug's rim patch on the second mug: the frame ends nearer the second rim's axis."""
    start = _off(mugs.frame_b, (0.012, 0.008, 0.0), 4.0)
    r = refine_frame(start, mugs.cloud_b, [mugs.patch])
    assert r.accepted, r.reason
    axis_dist = lambda p: np.linalg.norm((p[:3, 3] - mugs.frame_b[:3, 3])[:2])  # noqa: E731 - the rim's axis is vertical
    assert axis_dist(r.pose) < 0.5 * axis_dist(start), (axis_dist(start), axis_dist(r.pose))


def test_best_patch_is_chosen_and_empty_patches_skipped(mugs, scene):
    """With the patch that fits and one of another place (the mug's base), the fitting one is chosen."""
    cloud = _observed(scene, mugs.a, mugs.pb)
    base = _patch(mugs.cloud_a, mugs.pa @ make_pose(None, (0.0, 0.0, 0.01)))
    start = _off(mugs.frame_a_again, (0.01, 0.0, 0.0), 0.0)
    r = refine_frame(start, cloud, [np.zeros((0, 3)), base, mugs.patch])
    assert r.accepted and r.demo == 2 and r.score > 0.9, r


def test_limits_leave_the_frame(mugs):
    start = _off(mugs.frame_b, (0.012, 0.008, 0.0), 4.0)
    r = refine_frame(start, mugs.cloud_b, [mugs.patch], LocalRegistrationSettings(max_shift=0.002))
    assert not r.accepted and np.array_equal(r.pose, start) and "beyond" in r.reason
    r = refine_frame(start, mugs.cloud_b, [mugs.patch], LocalRegistrationSettings(min_fitness=1.01))
    assert not r.accepted and np.array_equal(r.pose, start) and "min_fitness" in r.reason
    far = _off(mugs.frame_b, (0.5, 0.0, 0.0), 0.0)
    r = refine_frame(far, mugs.cloud_b, [mugs.patch])
    assert not r.accepted and np.array_equal(r.pose, far)


def test_refine_relation_carries_the_demo_relation(mugs, scene):
    """A 'demo' of the first mug with a query pose 1 cm off its rim (an alignment error): registered
    with the same demo for both objects, the error cancels and T_B is the identity relation."""
    cloud = _observed(scene, mugs.a, mugs.pb)
    demo_query = _off(mugs.frame_a, (0.01, 0.0, 0.0), 0.0)
    patch = _patch(mugs.cloud_a, demo_query)
    patches = DemoPatches("bowl_on_mug", 0.05, [patch], [patch])
    # both localisations missed differently
    truth = mugs.pb @ np.linalg.inv(mugs.pa) @ demo_query
    parent_start, child_start = _off(truth, (0.008, 0.0, 0.004), 0.0), _off(truth, (-0.006, 0.006, 0.0), 0.0)
    T_B, poses, info = refine_relation(parent_start, child_start, cloud, cloud, patches)
    assert info["accepted"] and info["demo"] == 0 and info["demos_fitted"] == 1
    # the rim centre maps onto itself and the rim's axis stays vertical (a spin about it is free)
    o = truth[:3, 3]
    assert np.linalg.norm(transform_points(T_B, o[None])[0] - o) < 0.003, T_B
    assert (T_B[:3, :3] @ [0.0, 0.0, 1.0])[2] > np.cos(np.radians(2.0)), T_B
    assert np.linalg.norm(poses["parent"][:3, 3] - truth[:3, 3]) < 0.003
    # one role: the other frame stays as given
    T_B, poses, info = refine_relation(parent_start, child_start, cloud, cloud, patches,
                                       LocalRegistrationSettings(roles=["parent"]))
    assert set(info) >= {"parent"} and "child" not in info and np.array_equal(poses["child"], child_start)
    assert np.allclose(T_B, poses["parent"] @ np.linalg.inv(child_start))
    # nothing within the limits: T_B of the given frames
    T_B, _, info = refine_relation(parent_start, child_start, cloud, cloud, patches,
                                   LocalRegistrationSettings(max_shift=0.001))
    assert not info["accepted"] and np.allclose(T_B, parent_start @ np.linalg.inv(child_start))


def test_bad_input(mugs):
    with pytest.raises(RndfError, match="finite"):
        refine_frame(mugs.frame_b, np.full((100, 3), np.nan), [mugs.patch])
    with pytest.raises(RndfError, match="finite"):
        refine_frame(mugs.frame_b, np.zeros((0, 3)), [mugs.patch])
    with pytest.raises(RndfError, match="at least one"):
        refine_frame(mugs.frame_b, mugs.cloud_b, [np.zeros((0, 3))])
    with pytest.raises(RndfError, match="dof"):
        refine_frame(mugs.frame_b, mugs.cloud_b, [mugs.patch], LocalRegistrationSettings(dof="affine"))
    with pytest.raises(RndfError, match="choose"):
        refine_frame(mugs.frame_b, mugs.cloud_b, [mugs.patch], LocalRegistrationSettings(choose="median"))
    with pytest.raises(RndfError, match="roles"):
        DemoPatches("t", 0.05, [mugs.patch], [mugs.patch]).of("table")
    with pytest.raises(RndfError, match="roles"):
        refine_frame(mugs.frame_b, mugs.cloud_b, [mugs.patch], LocalRegistrationSettings(roles=["rack"]))


def _fake(mugs, names=None):
    demos = [SimpleNamespace(task="bowl_on_mug", index=k, parent_id=f"mug_{k}", child_id=f"bowl_{k}",
                             placed_clouds=lambda source="final": (mugs.cloud_a, mugs.cloud_a)) for k in range(2)]
    meta = {"demos": names or [f"bowl_on_mug/{k}:mug_{k}+bowl_{k}" for k in range(2)], "clouds_from": "start",
            "demo_query_poses": {"0": mugs.frame_a.tolist(), "1": make_pose(None, (5.0, 0, 0)).tolist()}}
    return SimpleNamespace(task="bowl_on_mug", meta=meta), demos


def test_build_patches_save_load(mugs, tmp_path):
    targets, demos = _fake(mugs)
    p = build_patches(targets, demos)
    # demo 1's query pose is far from its cloud: no patch, recorded as empty
    assert len(p.parent[0]) > 100 and len(p.parent[1]) == 0 and p.meta["empty"]["parent"] == [1]
    assert np.abs(p.parent[0]).max() <= 0.05 + 1e-9
    p.save(tmp_path / "patches.pt")
    q = DemoPatches.load(tmp_path / "patches.pt", task="bowl_on_mug")
    assert np.allclose(q.parent[0], p.parent[0], atol=1e-6) and q.demos == p.demos
    with pytest.raises(RndfError, match="built for task"):
        DemoPatches.load(tmp_path / "patches.pt", task="mug_on_rack")
    with pytest.raises(RndfError, match="does not exist"):
        DemoPatches.load(tmp_path / "none.pt")


def test_build_patches_refuses_other_demos(mugs):
    targets, demos = _fake(mugs, names=["bowl_on_mug/0:mug_9+bowl_9", "bowl_on_mug/1:mug_1+bowl_1"])
    with pytest.raises(RndfError, match="same demo directory"):
        build_patches(targets, demos)


def _translation_icp_alone(src, points, tree, s):
    """One source registered on its own: the mean residual within each distance, iterated."""
    t = np.zeros(3)
    for dist in s.distances:
        for _ in range(int(s.iterations)):
            d, idx = tree.query(src + t, distance_upper_bound=float(dist))
            hit = np.isfinite(d)
            if not hit.any():
                break
            step = (points[idx[hit]] - (src[hit] + t)).mean(0)
            t += step
            if np.linalg.norm(step) < s.tolerance:
                break
    return t


def test_sources_registered_together_move_as_if_alone():
    """All demos' patches share one k-d tree query per step, yet each stops on its own: one that
    converges at once, one far off, one out of reach of the target (never moves)."""
    from scipy.spatial import cKDTree

    from rndf.inference.local_registration import _translation_icp

    rng = np.random.default_rng(0)
    points = rng.normal(size=(400, 3)) * [0.04, 0.04, 0.01]
    s = LocalRegistrationSettings()
    sources = [points[:150] + [0.0005, 0.0, 0.0], points[100:300] + [0.012, -0.008, 0.004],
               points[50:120] + [0.5, 0.0, 0.0], rng.normal(size=(90, 3)) * 0.03 + [0.01, 0.0, 0.0]]
    tree = cKDTree(points)
    together = _translation_icp(sources, (points, tree), s)
    for src, D in zip(sources, together):
        assert np.allclose(D[:3, :3], np.eye(3))
        np.testing.assert_allclose(D[:3, 3], _translation_icp_alone(src, points, tree, s), atol=1e-12)
    assert np.allclose(together[2][:3, 3], 0.0)
    assert np.linalg.norm(together[1][:3, 3] + [0.012, -0.008, 0.004]) < 0.002

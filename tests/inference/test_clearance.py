"""The clearance step: a child sunk into its parent is pushed out far enough to pass the check;
a good placement is left (nearly) where it is; bad input is a clear error."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.geometry import make_pose, yaw_rotation
from rndf.inference.clearance import ClearanceSettings, resolve_overlap
from rndf.objects.instance import list_instances
from rndf.sim import cameras_from_config
from rndf.tasks import check_success, load_task
from rndf.tasks.oracle import oracle_relation

TASKS = ["mug_on_rack", "bowl_on_mug", "bottle_in_container"]


def _observed(task, objects_dir, scene, seed=0):
    """The pair observed apart on the table, as an upright trial sees them, and the oracle placement."""
    spec = load_task(task)
    parent = list_instances(objects_dir / spec.parent)[0]
    child = list_instances(objects_dir / spec.child)[0]
    rng = np.random.default_rng(seed)
    top = scene.table_top
    pp = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, -0.1, top))
    cp = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.18, top))
    pb, cb = scene.add_object(parent, pp, fixed=True), scene.add_object(child, cp, fixed=True)
    clouds, views = scene.observe_views(cameras_from_config(scene.cfg["cameras"]), [pb, cb],
                                        max_dist_from_mean=scene.cfg["max_dist_from_mean"],
                                        names={pb: "parent", cb: "child"})
    scene.remove(cb)
    scene.remove(pb)
    placed = pp @ oracle_relation(scene, parent, child, spec.relation, rng)
    return spec, parent, child, pp, cp, placed, clouds[pb], clouds[cb], views


def _into_parent(spec, placed) -> np.ndarray:
    if spec.relation.kind == "rest_on":
        return np.array([0.0, 0.0, -1.0])
    return -placed[:3, 0]   # the peg into the mug's wall


@pytest.mark.parametrize("task, depth", [("mug_on_rack", 0.012), ("bowl_on_mug", 0.008)])
def test_sunk_child_is_pushed_out_and_passes(task, depth, objects_dir, scene):
    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed(task, objects_dir, scene)
    sunk = make_pose(None, depth * _into_parent(spec, placed)) @ placed
    assert not check_success(scene, parent, child, pp, sunk, spec.success, relation=spec.relation).success
    res = resolve_overlap(sunk @ np.linalg.inv(cp), parent_pts, child_pts, views)
    assert res.overlap_m > 0.005 and res.cleared
    assert 0.004 < np.linalg.norm(res.push) <= 0.015
    result = check_success(scene, parent, child, pp, res.T_B @ cp, spec.success, relation=spec.relation)
    assert result.success, result.to_dict()


def test_bottle_pushed_into_a_wall_comes_out(objects_dir, scene):
    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed("bottle_in_container", objects_dir,
                                                                                  scene)
    # along the container's x axis until the bottle is 8 mm into the wall
    pb, cb = scene.add_object(parent, pp, fixed=True), scene.add_object(child, placed, fixed=True)
    for shift in np.arange(0.0, 0.2, 0.001):
        scene.set_pose(cb, make_pose(None, shift * pp[:3, 0]) @ placed)
        if scene.penetration(pb, cb) >= 0.008:
            break
    scene.remove(cb)
    scene.remove(pb)
    into = make_pose(None, shift * pp[:3, 0]) @ placed
    assert not check_success(scene, parent, child, pp, into, spec.success, relation=spec.relation).no_penetration
    res = resolve_overlap(into @ np.linalg.inv(cp), parent_pts, child_pts, views)
    assert res.cleared and np.linalg.norm(res.push) > 0.004
    assert check_success(scene, parent, child, pp, res.T_B @ cp, spec.success, relation=spec.relation).success


@pytest.mark.parametrize("task", TASKS)
def test_good_placement_is_left_nearly_where_it_is(task, objects_dir, scene):
    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed(task, objects_dir, scene)
    res = resolve_overlap(placed @ np.linalg.inv(cp), parent_pts, child_pts, views)
    assert np.linalg.norm(res.push) <= 0.006
    assert check_success(scene, parent, child, pp, res.T_B @ cp, spec.success, relation=spec.relation).success


@pytest.mark.parametrize("task", ["mug_on_rack", "bowl_on_mug"])
def test_witness_points_give_the_same_push_as_testing_every_point(task, objects_dir, scene):
    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed(task, objects_dir, scene)
    rng = np.random.default_rng(1)
    for depth in (0.006, 0.012):
        into = _into_parent(spec, placed) + rng.normal(0.0, 0.3, 3)
        T_B = make_pose(None, depth * into / np.linalg.norm(into)) @ placed @ np.linalg.inv(cp)
        every = resolve_overlap(T_B, parent_pts, child_pts, views, ClearanceSettings(witnesses=0))
        fast = resolve_overlap(T_B, parent_pts, child_pts, views, ClearanceSettings(witnesses=8))
        assert every.overlap_m > 0 and np.any(every.push)
        assert np.array_equal(every.T_B, fast.T_B) and every.overlap_m == fast.overlap_m
        assert every.cleared == fast.cleared


@pytest.mark.parametrize("task", ["mug_on_rack", "bowl_on_mug"])
def test_bounded_distances_give_the_push_of_exact_ones(task, objects_dir, scene, monkeypatch):
    """The search measures distances only up to twice the clearance; measuring all of them
    (the bound ignored) gives the same push and overlap."""
    from rndf.inference import clearance

    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed(task, objects_dir, scene)
    into = _into_parent(spec, placed)
    T_B = make_pose(None, 0.01 * into) @ placed @ np.linalg.inv(cp)
    bounded = resolve_overlap(T_B, parent_pts, child_pts, views)
    exact_call = clearance._SignedDistance.__call__
    monkeypatch.setattr(clearance._SignedDistance, "__call__", lambda self, pts, bound=np.inf: exact_call(self, pts))
    exact = resolve_overlap(T_B, parent_pts, child_pts, views)
    assert exact.overlap_m > 0 and np.any(exact.push)
    assert np.array_equal(exact.T_B, bounded.T_B) and exact.overlap_m == bounded.overlap_m


def test_child_far_from_the_parent_is_not_moved(objects_dir, scene):
    *_, cp, placed, parent_pts, child_pts, views = _observed("bottle_in_container", objects_dir, scene)
    res = resolve_overlap(make_pose(None, (0.0, 0.0, 0.3)) @ placed @ np.linalg.inv(cp), parent_pts, child_pts, views)
    assert res.overlap_m == 0.0 and np.all(res.push == 0.0) and res.cleared


def test_bad_input_is_a_clear_error(objects_dir, scene):
    *_, cp, placed, parent_pts, child_pts, views = _observed("bottle_in_container", objects_dir, scene)
    T_B = placed @ np.linalg.inv(cp)
    with pytest.raises(RndfError, match="child cloud has NaN"):
        resolve_overlap(T_B, parent_pts, np.r_[child_pts, [[np.nan, 0, 0]]], views)
    with pytest.raises(RndfError, match="parent cloud must be a non-empty"):
        resolve_overlap(T_B, np.zeros((0, 3)), child_pts, views)
    with pytest.raises(RndfError, match="T_B must be a finite 4x4 pose"):
        resolve_overlap(np.full((4, 4), np.nan), parent_pts, child_pts, views)
    with pytest.raises(RndfError, match="no 'parent' object"):
        resolve_overlap(T_B, parent_pts, child_pts, type(views)(views.cameras, views.depth, views.labels, {"child": 1}))


def test_overlap_beyond_max_push_leaves_the_pose(objects_dir, scene):
    spec, parent, child, pp, cp, placed, parent_pts, child_pts, views = _observed("mug_on_rack", objects_dir, scene)
    T_B = make_pose(None, 0.012 * _into_parent(spec, placed)) @ placed @ np.linalg.inv(cp)
    res = resolve_overlap(T_B, parent_pts, child_pts, views, ClearanceSettings(max_push=0.004))
    assert not res.cleared and res.overlap_m > 0.005 and res.residual_m == res.overlap_m
    assert np.array_equal(res.T_B, T_B) and not np.any(res.push)


def test_relation_with_views_ends_with_the_clearance_step(objects_dir, scene):
    from rndf.inference.relation import LocalizeSettings, Relation

    *_, cp, placed, parent_pts, child_pts, views = _observed("mug_on_rack", objects_dir, scene)
    rel = Relation.load("mug_on_rack", settings=LocalizeSettings(n_inits=2, n_iters=3, n_points=300),
                        registration=False)
    plain = rel.infer_relation(parent_pts, child_pts, seed=3)
    placed_T = rel.infer_relation(parent_pts, child_pts, seed=3, views=views)
    assert np.array_equal(rel.last.T_B_localised, plain) and rel.last.registration is None
    want = resolve_overlap(plain, parent_pts, child_pts, views)
    assert np.array_equal(placed_T, want.T_B) and rel.last.clearance.overlap_m == want.overlap_m


def test_relation_registers_the_frames_before_the_clearance_step(objects_dir, scene):
    from rndf.inference.local_registration import DemoPatches, refine_relation
    from rndf.inference.relation import LocalizeSettings, Relation

    *_, parent_pts, child_pts, views = _observed("mug_on_rack", objects_dir, scene)
    rel = Relation.load("mug_on_rack", settings=LocalizeSettings(n_inits=2, n_iters=3, n_points=300))
    assert rel.patches is not None and rel.patches.task == "mug_on_rack"
    T_B = rel.infer_relation(parent_pts, child_pts, seed=3)
    want, _, info = refine_relation(rel.last.frames["parent"], rel.last.frames["child"], parent_pts, child_pts,
                                    rel.patches)
    assert np.array_equal(T_B, want) and rel.last.registration == info and rel.last.clearance is None
    placed = rel.infer_relation(parent_pts, child_pts, seed=3, views=views)
    assert np.array_equal(placed, resolve_overlap(want, parent_pts, child_pts, views).T_B)
    with pytest.raises(RndfError, match="cannot refine the relation of mug_on_rack"):
        Relation(rel.parent_ndf, rel.child_ndf, rel.targets, patches=DemoPatches.load("models/patches_bowl_on_mug.pt"))


def test_views_give_back_each_named_objects_cloud(objects_dir, scene):
    from scipy.spatial import cKDTree

    *_, parent_pts, child_pts, views = _observed("mug_on_rack", objects_dir, scene)
    for role, cloud in (("parent", parent_pts), ("child", child_pts)):
        back = views.points_of(role)
        assert len(back) > 500
        assert np.quantile(cKDTree(cloud).query(back)[0], 0.95) < 0.003, role


def test_with_obstacles_the_push_also_clears_the_child_from_an_observed_obstacle(objects_dir, scene):
    """supp. A7's collision cost: a mug hung on the peg that cuts 5 mm into another mug beside it,
    along the peg. The push that clears it from the rack alone leaves it inside the other mug (as
    the views tell); with `obstacles` the push clears it from both, and the peg still passes
    through its handle."""
    from rndf.inference.clearance import _SignedDistance
    from rndf.geometry import transform_points
    from rndf.tasks.placement import check_placement

    spec, rack, mug, pp, cp, placed, rack_pts, mug_pts, _ = _observed("mug_on_rack", objects_dir, scene)
    lo, hi = (np.asarray(b) for b in mug.meta["bounds"])
    _, peg = rack.frame("peg_tip")
    along = np.sign(placed[:3, 1] @ (pp[:3, :3] @ peg))     # the mug's y, the handle hole's axis, along the peg
    beside = placed @ make_pose(None, (0.0, -along * (hi[1] - lo[1] - 0.005), 0.0))
    bodies = {scene.add_object(rack, pp, fixed=True): "parent", scene.add_object(mug, cp, fixed=True): "child",
              scene.add_object(mug, beside, fixed=True): "obstacle"}
    try:
        _, views = scene.observe_views(cameras_from_config(scene.cfg["cameras"]), list(bodies),
                                       max_dist_from_mean=scene.cfg["max_dist_from_mean"], names=bodies)
    finally:
        for b in bodies:
            scene.remove(b)
    T_B = placed @ np.linalg.inv(cp)
    s = ClearanceSettings(obstacles=True)
    to_obstacle = _SignedDistance(views.points_of("obstacle"), views, "obstacle", s.obstacle_max_behind)
    alone = resolve_overlap(T_B, rack_pts, mug_pts, views)
    assert alone.cleared and to_obstacle(transform_points(alone.T_B, mug_pts)).min() < 0
    both = resolve_overlap(T_B, rack_pts, mug_pts, views, s)
    assert both.cleared and np.linalg.norm(both.push) > np.linalg.norm(alone.push) + 0.004
    assert to_obstacle(transform_points(both.T_B, mug_pts)).min() > 0    # every point out (the tested ones by 2 mm)
    assert check_placement("peg_through_handle", spec.relation, rack, mug, pp, both.T_B @ cp).in_place

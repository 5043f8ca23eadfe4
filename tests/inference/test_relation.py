"""Targets from demos and relational inference: shapes, rigid T_B, files, wrong-model errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.config_store import settings_of
from rndf.demos import read_demos
from rndf.demos.make import make_demos
from rndf.errors import RndfError
from rndf.inference.relation import LocalizeSettings, RelationTargets, build_targets, infer_relation
from rndf.models import NDF, NDFConfig
from rndf.objects.instance import list_instances
from rndf.tasks import load_task

TINY = NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                 normalize_scale=True, normalize_latent=True)
FAST = LocalizeSettings(n_inits=2, n_iters=5, n_points=200)


@pytest.fixture(scope="module")
def setup(tmp_path_factory, objects_dir, scene_cfg):
    task = load_task("bowl_on_mug")
    out = tmp_path_factory.mktemp("demos")
    make_demos(task, list_instances(objects_dir / "mug", "train"), list_instances(objects_dir / "bowl", "train"),
               scene_cfg, 2, 0, out, {})
    torch.manual_seed(0)
    return task, read_demos(out), NDF(TINY, "mug").eval(), NDF(TINY, "bowl").eval()


def test_targets_are_aligned_over_demos_and_round_trip(setup, tmp_path):
    task, demos, mug, bowl = setup
    t = build_targets(task.name, mug, bowl, demos, n_query=50, rounds=2, settings=FAST)
    assert t.query.shape == (50, 3) and np.allclose(t.query.mean(0), 0, atol=1e-12)
    assert t.target_parent.shape == (50, mug.descriptor_dim) and t.target_child.shape == (50, bowl.descriptor_dim)
    assert len(t.meta["alignment_losses"]) == 2 and len(t.meta["alignment_losses"][0]) == 2
    t.save(tmp_path / "t.pt")
    back = RelationTargets.load(tmp_path / "t.pt", task="bowl_on_mug")
    assert np.allclose(back.target_parent, t.target_parent, atol=1e-6)
    assert np.allclose(back.distance_child, t.distance_child, atol=1e-6)
    with pytest.raises(RndfError, match="built for task 'bowl_on_mug', not 'mug_on_rack'"):
        RelationTargets.load(tmp_path / "t.pt", task="mug_on_rack")
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(RndfError, match="corrupt"):
        RelationTargets.load(tmp_path / "bad.pt")


def test_infer_relation_gives_a_rigid_transform_and_checks_models(setup):
    task, demos, mug, bowl = setup
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=0, settings=FAST)
    d = demos[1]
    res = infer_relation(mug, bowl, t, d.parent_start_cloud, d.child_start_cloud, FAST)
    R = res.T_B[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.isclose(np.linalg.det(R), 1.0)
    with pytest.raises(RndfError, match="need a bowl NDF as child"):
        infer_relation(mug, mug, t, d.parent_start_cloud, d.child_start_cloud, FAST)
    with pytest.raises(RndfError, match="empty point cloud"):
        infer_relation(mug, bowl, t, np.zeros((0, 3)), d.child_start_cloud, FAST)


def test_query_distances_are_those_of_the_aligned_demo_poses_and_feed_the_surface_term(setup):
    from dataclasses import replace

    from rndf.inference.relation import cloud_distances

    task, demos, mug, bowl = setup
    whole = LocalizeSettings(n_inits=2, n_iters=5, n_points=10**6)     # no subsampling
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=0, settings=whole, clouds_from="start")
    ref = next(d for d in demos if d.keypoint is not None)
    parent, child = ref.placed_clouds("start")
    at = t.query + ref.keypoint
    assert np.allclose(t.distance_parent, cloud_distances(parent, at), atol=1e-9)
    assert np.allclose(t.distance_child, cloud_distances(child, at), atol=1e-9)
    assert np.median(t.distance_child) < 0.05        # the keypoint sits on the child
    weighted = replace(FAST, surface_weight=0.5)
    res = infer_relation(mug, bowl, t, ref.parent_start_cloud, ref.child_start_cloud, weighted)
    assert np.isfinite(res.parent_frame.loss) and np.isfinite(res.child_frame.loss)
    t.distance_child = None
    with pytest.raises(RndfError, match="rebuild them"):
        infer_relation(mug, bowl, t, ref.parent_start_cloud, ref.child_start_cloud, weighted)


def test_unaligned_ablation_averages_descriptors_at_each_demos_keypoint(setup):
    from pipelines.build_targets import demo_keypoint
    from rndf.geometry import make_pose, transform_points
    from rndf.inference.relation import descriptors_at

    task, demos, mug, bowl = setup
    keypoints = [demo_keypoint(d, task) for d in demos]
    assert np.allclose(keypoints[0], demos[0].keypoint, atol=1e-6) and demos[1].keypoint is None
    whole = LocalizeSettings(n_inits=2, n_iters=5, n_points=10**6)     # no subsampling
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=0, settings=whole, keypoints=keypoints)
    assert t.meta["alignment"] == "keypoints" and t.meta["alignment_losses"] == []
    expected = np.mean([descriptors_at(mug, d.parent_final_cloud, transform_points(make_pose(None, kp), t.query))
                        for d, kp in zip(demos, keypoints)], axis=0)
    assert np.allclose(t.target_parent, expected, atol=1e-5)
    with pytest.raises(RndfError, match="rounds=0"):
        build_targets(task.name, mug, bowl, demos, n_query=30, rounds=1, settings=FAST, keypoints=keypoints)


def test_a_query_subset_localises_the_whole_set(setup):
    """With n_query < |X| the returned pose is still that of the whole zero-mean query set."""
    from rndf.geometry import make_pose, transform_points
    from rndf.inference.relation import localize

    task, demos, mug, _ = setup
    rng = np.random.default_rng(0)
    query = rng.normal(size=(80, 3)) * 0.02
    query -= query.mean(0)
    truth = make_pose(None, demos[0].parent_final_cloud.mean(0) + [0.0, 0.0, 0.02])
    from rndf.inference.relation import descriptors_at

    target = descriptors_at(mug, demos[0].parent_final_cloud, transform_points(truth, query))
    s = LocalizeSettings(n_inits=1, n_iters=0, n_points=10**6, n_query=20)
    res = localize(mug, demos[0].parent_final_cloud, query, target, s, seed=0)
    # the same draws as `localize`, then localize_frame on the subset directly (it centres it)
    from rndf.inference.localize import localize_frame

    draws = np.random.default_rng(0)
    keep = draws.choice(80, 20, replace=False)
    direct = localize_frame(mug, demos[0].parent_final_cloud, query[keep], target[keep], n_inits=1, n_iters=0,
                            lr=s.lr, seed=int(draws.integers(1 << 30)))
    sub = query[keep]
    assert np.allclose(transform_points(res.pose, sub), transform_points(direct.pose, sub - sub.mean(0)), atol=1e-9)
    assert not np.allclose(res.pose, direct.pose)


def test_aligning_on_both_objects_fits_each_demo_on_parent_and_child(setup):
    task, demos, mug, bowl = setup
    t = build_targets(task.name, mug, bowl, demos, n_query=40, rounds=1, settings=FAST, align_on="both")
    assert t.meta["align_on"] == "both" and len(t.meta["alignment_losses"][0]) == len(demos)
    parent_only = build_targets(task.name, mug, bowl, demos, n_query=40, rounds=1, settings=FAST)
    # the joint loss adds the child's descriptor distance to the parent's
    assert min(t.meta["alignment_losses"][0]) > min(parent_only.meta["alignment_losses"][0])
    with pytest.raises(RndfError, match="align_on must be parent or both"):
        build_targets(task.name, mug, bowl, demos, n_query=40, rounds=1, settings=FAST, align_on="child")


def test_start_clouds_are_carried_to_the_placed_poses(setup):
    task, demos, mug, bowl = setup
    d = demos[0]
    parent, child = d.placed_clouds("start")
    final_parent, final_child = d.placed_clouds("final")
    assert final_child is d.child_final_cloud and len(child) == len(d.child_start_cloud)
    # the same object in the same pose, seen from the same cameras with or without the other in the way
    for moved, seen in ((parent, final_parent), (child, final_child)):
        gap = np.linalg.norm(moved[:, None] - seen[None, ::7], axis=-1).min(0)
        assert np.median(gap) < 0.005
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=0, settings=FAST, clouds_from="start")
    assert t.meta["clouds_from"] == "start"
    with pytest.raises(RndfError, match="clouds_from must be final or start"):
        build_targets(task.name, mug, bowl, demos, n_query=30, rounds=0, settings=FAST, clouds_from="both")


def test_attached_query_distances_equal_a_fresh_builds(setup):
    from dataclasses import replace

    from rndf.inference.relation import attach_query_distances

    task, demos, mug, bowl = setup
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=1, settings=FAST, clouds_from="start")
    old = replace(t, distance_parent=None, distance_child=None)
    attach_query_distances(old, demos, FAST.n_points)
    assert np.array_equal(old.distance_parent, t.distance_parent)
    assert np.array_equal(old.distance_child, t.distance_child)
    with pytest.raises(RndfError, match="built from 2 demos, not 1"):
        attach_query_distances(old, demos[:1], FAST.n_points)
    old.meta = {**old.meta, "seed": 99}
    with pytest.raises(RndfError, match="query set drawn from their seed differs"):
        attach_query_distances(old, demos, FAST.n_points)


def test_relation_defaults_to_the_evaluations_localisation(setup):
    from rndf.inference.relation import Relation
    from tests.conftest import compose_config

    def evaluated(*overrides: str) -> LocalizeSettings:
        """What `pipelines.evaluate` localises with (as rndf.evaluation.predictors builds it)."""
        return settings_of("localize", compose_config("evaluate", list(overrides)).eval.localize)

    task, demos, _, _ = setup
    cfg = NDFConfig(**{**TINY.to_dict(), "frame_head": True})
    mug, bowl = NDF(cfg, "mug").eval(), NDF(cfg, "bowl").eval()
    t = build_targets(task.name, mug, bowl, demos, n_query=20, rounds=0, settings=FAST)
    assert Relation(mug, bowl, t).settings == evaluated() == LocalizeSettings.preset("frames")
    t.frame_query_parent = t.frame_query_child = None     # NDFs without a frame head: random inits
    random = evaluated("eval/localize=random")
    assert random != evaluated() and random.frame_inits == 0
    assert Relation(mug, bowl, t).settings == random == LocalizeSettings.preset("random")
    t.distance_parent = t.distance_child = None         # targets from before the distances
    assert random.surface_weight > 0 and Relation(mug, bowl, t).settings.surface_weight == 0.0
    with pytest.raises(RndfError, match="unknown localisation preset 'fast'; choose one of frames, random"):
        LocalizeSettings.preset("fast")


def test_targets_refuse_a_checkpoint_other_than_the_one_they_were_built_with(setup, tmp_path):
    from rndf.models import load_ndf, save_ndf

    task, demos, mug, bowl = setup
    paths = {}
    for name, ndf in (("mug", mug), ("bowl", bowl), ("bowl_b", NDF(TINY, "bowl").eval())):
        paths[name] = tmp_path / f"{name}.ckpt"
        save_ndf(paths[name], ndf, {"data_dir": "d"}, "0" * 64, {"git_rev": "unknown"}, {})
    mug_f, bowl_f, other_f = (load_ndf(paths[k]) for k in ("mug", "bowl", "bowl_b"))
    t = build_targets(task.name, mug_f, bowl_f, demos, n_query=20, rounds=0, settings=FAST)
    t.meta.update(parent_checkpoint_sha256=mug_f.metadata["checkpoint_sha256"],
                  child_checkpoint_sha256=bowl_f.metadata["checkpoint_sha256"],
                  inputs={str(paths[k]): f.metadata["checkpoint_sha256"] for k, f in (("mug", mug_f), ("bowl", bowl_f))})
    t.check_models(mug_f, bowl_f)
    t.check_models(mug, bowl)   # modules not read from a file: nothing to compare
    with pytest.raises(RndfError, match="built with .*bowl.ckpt as the bowl NDF .*bowl_b.ckpt"):
        t.check_models(mug_f, other_f)


def test_targets_carry_the_query_frames_and_attaching_them_equals_a_fresh_build(setup, tmp_path):
    from dataclasses import replace

    from rndf.inference.localize import predicted_frame
    from rndf.inference.relation import attach_query_frames

    task, demos, _, _ = setup
    torch.manual_seed(1)
    cfg = replace(TINY, frame_head=True)
    mug, bowl = NDF(cfg, "mug").eval(), NDF(cfg, "bowl").eval()
    t = build_targets(task.name, mug, bowl, demos, n_query=30, rounds=1, settings=FAST, clouds_from="start")
    assert t.frame_query_parent.shape == (2, 4, 4) and t.frame_query_child.shape == (2, 4, 4)
    t.save(tmp_path / "t.pt")
    back = RelationTargets.load(tmp_path / "t.pt", task=task.name)
    assert np.allclose(back.frame_query_child, t.frame_query_child, atol=1e-6)
    old = replace(t, frame_query_parent=None, frame_query_child=None)
    attach_query_frames(old, demos, mug, bowl, FAST.n_points)
    assert np.array_equal(old.frame_query_parent, t.frame_query_parent)
    assert np.array_equal(old.frame_query_child, t.frame_query_child)
    # demo 1's query pose, seen from the frame the parent NDF predicts on its cloud
    from rndf.inference.relation import _redrawn

    _, clouds, poses = _redrawn(t, demos, FAST.n_points)
    F = predicted_frame(mug, mug.encode(torch.tensor(clouds[1][0][None], dtype=torch.float32)))
    assert np.allclose(F @ t.frame_query_parent[1], poses[1], atol=1e-6)
    # NDFs without a frame head: no frames
    plain = build_targets(task.name, *setup[2:], demos, n_query=30, rounds=0, settings=FAST)
    assert plain.frame_query_parent is None and plain.frame_query_child is None


@pytest.fixture(scope="module")
def upright_mug_scene(objects_dir, scene_cfg):
    """The release bowl_on_mug relation and an upright mug (on the table) with a bowl in the air."""
    from rndf.evaluation.relational import observe_views, trial_setup
    from rndf.inference.relation import Relation
    from rndf.sim import Scene

    scene = Scene(scene_cfg)
    setup = trial_setup(scene, "arbitrary", list_instances(objects_dir / "mug", "val"),
                        list_instances(objects_dir / "bowl", "val"), np.random.default_rng(0))
    parent, child, _ = observe_views(scene, setup)
    return Relation.load("bowl_on_mug"), parent, child, scene.table_top


def _up_cos(rel, res) -> float:
    return float((res.parent_frame.pose[:3, :3] @ rel.targets.query_up())[2])


@pytest.mark.parametrize("turn_deg, turns, wrong_up", [(180, [180.0], (-1.0, -0.9)), (90, [90.0, 180.0, 270.0], (-0.3, 0.3))])
def test_an_upside_down_or_tilted_parent_frame_is_corrected_by_the_hypotheses_and_the_up_prior(
        upright_mug_scene, turn_deg, turns, wrong_up):
    import copy
    import dataclasses

    from scipy.spatial.transform import Rotation

    rel, parent, child, table = upright_mug_scene
    plain = infer_relation(rel.parent_ndf, rel.child_ndf, rel.targets, parent, child, rel.settings, 0, support_z=table)
    assert _up_cos(rel, plain) > 0.95
    # a frame head that finds the mug upside down or on its side: its only init stays there
    turned = copy.copy(rel.targets)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("x", turn_deg, degrees=True).as_matrix()
    turned.frame_query_parent = rel.targets.frame_query_parent @ T
    wrong = infer_relation(rel.parent_ndf, rel.child_ndf, turned, parent, child, rel.settings, 0, support_z=table)
    assert wrong_up[0] <= _up_cos(rel, wrong) <= wrong_up[1]
    hyp = dataclasses.replace(rel.settings, flip_roles=["parent"], turns_deg=turns, up_weight=0.1)
    fixed = infer_relation(rel.parent_ndf, rel.child_ndf, turned, parent, child, hyp, 0, support_z=table)
    assert len(fixed.parent_frame.init_losses) == 1 + 2 * len(turns) and len(fixed.child_frame.init_losses) == 1
    assert _up_cos(rel, fixed) > 0.95
    assert np.linalg.norm(fixed.T_B[:3, 3] - plain.T_B[:3, 3]) < 0.005


def test_the_up_prior_leaves_a_parent_in_the_air_and_the_child_alone(upright_mug_scene):
    import dataclasses

    from rndf.inference.relation import parent_rests

    rel, parent, child, table = upright_mug_scene
    assert parent_rests(parent, table, 0.01) and not parent_rests(parent + [0, 0, 0.2], table, 0.01)
    hyp = dataclasses.replace(rel.settings, flip_roles=["parent"], up_weight=10.0)
    # every hypothesis pays the prior but none is preferred for it in the air: the lowest loss wins
    lifted = parent + [0, 0, 0.2]
    chosen = infer_relation(rel.parent_ndf, rel.child_ndf, rel.targets, lifted, child, hyp, 0, support_z=table)
    assert chosen.parent_frame.best_init == int(np.argmin(chosen.parent_frame.init_losses))
    # the child (in an arbitrary orientation) is localised as without the prior
    base = infer_relation(rel.parent_ndf, rel.child_ndf, rel.targets, parent, child, rel.settings, 0, support_z=table)
    with_prior = infer_relation(rel.parent_ndf, rel.child_ndf, rel.targets, parent, child, hyp, 0, support_z=table)
    assert np.allclose(with_prior.child_frame.pose, base.child_frame.pose)


def test_distinct_minima_keep_the_best_of_each_place_and_turn():
    from scipy.spatial.transform import Rotation

    from rndf.geometry import make_pose
    from rndf.inference.localize import LocalizationResult
    from rndf.inference.relation import distinct_minima

    turn = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    poses = np.stack([make_pose(None, (0.0, 0.0, 0.0)), make_pose(None, (0.01, 0.0, 0.0)),     # one place
                      make_pose(None, (0.2, 0.0, 0.0)),                                          # another
                      make_pose(turn, (0.0, 0.0, 0.0)), make_pose(None, (0.21, 0.0, 0.0))])   # turned; near 2
    res = LocalizationResult(poses[1], 0.1, np.array([0.3, 0.1, 0.5, 0.4, 0.2]), poses, 1)
    assert distinct_minima(res, 5, 0.03, 45.0) == [1, 4, 3]
    assert distinct_minima(res, 2, 0.03, 45.0) == [1, 4]
    res.init_scores = np.array([0.3, 0.1, 0.05, 0.4, 0.2])     # a prior re-ranks them
    assert distinct_minima(res, 5, 0.03, 45.0) == [2, 1, 3]


def test_infer_relations_ranks_the_distinct_minima_of_spun_parent_inits(upright_mug_scene):
    from scipy.spatial.transform import Rotation

    from rndf.inference.relation import CandidateSettings

    rel, parent, child, table = upright_mug_scene
    one = rel.infer_relations(parent, child, seed=0, support_z=table)
    assert len(one) == 1 and np.allclose(one[0], rel.infer_relation(parent, child, seed=0, support_z=table))
    rel.candidates = CandidateSettings(k=3, spin_deg=[90.0, 180.0, 270.0])
    try:
        out = rel.infer_relations(parent, child, seed=0, support_z=table)
        run = rel.last
        # k in the call: two of them, the settings left as they were
        assert len(rel.infer_relations(parent, child, k=2, seed=0, support_z=table)) == 2 and rel.candidates.k == 3
    finally:
        rel.candidates = None
    assert len(run.localisation.parent_frame.init_losses) == 4 and len(out) == len(run.candidates) == 3
    scores = [c["score"] for c in run.candidates]
    assert scores == sorted(scores) and np.allclose(out[0], run.T_B)
    frames = [c["parent_frame"] for c in run.candidates]
    for i in range(3):
        for j in range(i):
            apart = np.linalg.norm(frames[i][:3, 3] - frames[j][:3, 3]) >= 0.03
            turned = Rotation.from_matrix(frames[i][:3, :3].T @ frames[j][:3, :3]).magnitude() >= np.deg2rad(45)
            assert apart or turned

"""Frame localisation recovers a known pose of the query set on a transformed cloud."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.inference import localize_frame
from rndf.inference.so3 import so3_exp
from rndf.models import NDF, NDFConfig


def test_so3_exp_matches_scipy_and_is_identity_at_zero():
    w = torch.randn(6, 3, dtype=torch.float64)
    assert np.allclose(so3_exp(w).numpy(), Rotation.from_rotvec(w.numpy()).as_matrix(), atol=1e-12)
    assert torch.equal(so3_exp(torch.zeros(1, 3)), torch.eye(3)[None])


def _untrained_field_and_target(n_query: int, offset):
    """(an untrained NDF, a Gaussian cloud, a zero-mean query set, its descriptors at `offset`)."""
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8,
                        normalize_scale=True)).eval()
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(300, 3)) * [0.05, 0.03, 0.08]
    query = rng.normal(size=(n_query, 3)) * 0.02
    query -= query.mean(0)
    target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                             torch.tensor((query + offset)[None], dtype=torch.float32))[0].detach()
    return ndf, cloud, query, target


def test_recovers_the_translation_of_the_query_set_from_nearby_starts():
    offset = np.array([0.03, 0.0, 0.05])
    ndf, cloud, query, target = _untrained_field_and_target(100, offset)
    R = Rotation.random(random_state=1).as_matrix()
    t = np.array([0.5, -0.2, 1.1])
    moved = cloud @ R.T + t
    truth = R @ offset + t
    # an untrained field is smooth but weakly discriminative: start at the true rotation and
    # within 3 cm of the cloud centre, and check that descent finds the query set's position
    init = np.repeat(R[None], 4, axis=0)
    res = localize_frame(ndf, moved, query, target, n_inits=4, n_iters=150, lr=5e-3,
                         init_rotations=init, translation_range=0.03, seed=0)
    assert res.loss <= res.init_losses.min() + 1e-9
    assert res.loss_curve.shape == (151, 4) and res.loss_curve[-1].min() < res.loss_curve[0].min()
    assert np.linalg.norm(res.pose[:3, 3] - truth) < 0.01


def test_target_of_the_wrong_size_is_a_clear_error():
    ndf = NDF(NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8))
    with pytest.raises(RndfError, match="another checkpoint"):
        localize_frame(ndf, np.random.rand(50, 3), np.random.rand(10, 3), np.zeros((10, 7)))


def test_localisation_with_the_canonical_descriptor_uses_the_plain_objective():
    import numpy as np
    import torch

    from rndf.inference import localize_frame
    from rndf.models import NDF, NDFConfig

    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                        normalize_scale=True, normalize_latent=True, canonical_head=True,
                        canonical_descriptor_weight=30.0)).eval()
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(300, 3)) * [0.05, 0.03, 0.08]
    query = rng.normal(size=(40, 3)) * 0.015
    query -= query.mean(0)
    with torch.no_grad():
        target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                                 torch.tensor((query + [0.02, 0, 0])[None], dtype=torch.float32))[0]
    res = localize_frame(ndf, cloud, query, target.numpy(), n_inits=3, n_iters=20)
    posed = query @ res.pose[:3, :3].T + res.pose[:3, 3]
    with torch.no_grad():
        d = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                            torch.tensor(posed[None], dtype=torch.float32))[0]
    assert abs(float((d - target).abs().mean()) - res.loss) < 1e-4


def test_an_extra_matching_term_adds_its_loss_on_its_own_cloud():
    from rndf.inference.localize import MatchTerm

    torch.manual_seed(0)
    a = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8)).eval()
    b = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8)).eval()
    rng = np.random.default_rng(0)
    cloud_a, cloud_b = rng.normal(size=(200, 3)) * 0.05, rng.normal(size=(200, 3)) * 0.04 + 0.1
    query = rng.normal(size=(30, 3)) * 0.02
    target_a, target_b = rng.normal(size=(30, a.descriptor_dim)), rng.normal(size=(30, b.descriptor_dim))
    kw = dict(n_inits=3, n_iters=0, seed=4)
    only_a = localize_frame(a, cloud_a, query, target_a, **kw)
    only_b = localize_frame(b, cloud_b, query, target_b, translation_range=0.1, **kw,
                            init_translations=only_a.init_poses[:, :3, 3],
                            init_rotations=only_a.init_poses[:, :3, :3])
    both = localize_frame(a, cloud_a, query, target_a, also=[MatchTerm(b, cloud_b, target_b, 0.5)], **kw)
    assert np.allclose(both.init_losses, only_a.init_losses + 0.5 * only_b.init_losses, atol=1e-6)
    assert all(p.requires_grad for p in b.parameters())   # frozen only while localising
    with pytest.raises(RndfError, match="for the mug NDF"):
        localize_frame(a, cloud_a, query, target_a, also=[MatchTerm(NDF(b.cfg, "mug"), cloud_b, target_a[:, :5])])


def test_max_offset_keeps_every_init_within_reach_of_the_cloud():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                        normalize_scale=True)).eval()
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(200, 3)) * 0.05
    query = rng.normal(size=(30, 3)) * 0.02
    query -= query.mean(0)
    far = query + [0.4, 0.0, 0.0]     # the target lies well away from the object
    target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                             torch.tensor(far[None], dtype=torch.float32))[0].detach().numpy()
    kw = dict(n_inits=4, n_iters=60, lr=2e-2, seed=0, translation_range=0.1)
    free = localize_frame(ndf, cloud, query, target, **kw)
    held = localize_frame(ndf, cloud, query, target, max_offset=0.06, **kw)
    dist = lambda r: np.linalg.norm(r.init_poses[:, :3, 3] - cloud.mean(0), axis=1)  # noqa: E731
    assert dist(free).max() > 0.1
    assert dist(held).max() <= 0.06 + 1e-6


def test_surface_term_adds_its_loss_and_brings_a_drifted_query_set_back_to_the_surface():
    from rndf.inference.localize import SurfaceTerm

    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                        normalize_scale=True)).eval()
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(400, 3))
    cloud = 0.05 * sphere / np.linalg.norm(sphere, axis=1, keepdims=True)
    query = rng.normal(size=(40, 3)) * 0.01
    query -= query.mean(0)
    at = query + [0.05, 0.0, 0.0]          # on the sphere's surface
    dist = np.linalg.norm(at[:, None] - cloud[None], axis=-1).min(-1)
    target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                             torch.tensor(at[None], dtype=torch.float32))[0].detach().numpy()
    start = dict(init_rotations=np.eye(3)[None].repeat(2, 0), init_translations=np.array([[0.13, 0, 0]] * 2))
    kw = dict(n_inits=2, seed=0, **start)
    plain = localize_frame(ndf, cloud, query, target, n_iters=0, **kw)
    with_term = localize_frame(ndf, cloud, query, target, n_iters=0, also=[SurfaceTerm(cloud, dist, 2.0)], **kw)
    posed = query + [0.13, 0, 0]
    d0 = np.linalg.norm(posed[:, None] - cloud[None], axis=-1).min(-1)   # clipped at 10 cm
    assert d0.max() > 0.1
    assert np.allclose(with_term.init_losses - plain.init_losses, 2.0 * np.abs(np.minimum(d0, 0.1) - dist).mean(), atol=1e-6)
    pulled = localize_frame(ndf, cloud, query, target, n_iters=150, lr=5e-3,
                            also=[SurfaceTerm(cloud, dist, 10.0)], **kw)
    # 8 cm out, the set comes back to where its points have their target distances
    assert np.linalg.norm(pulled.pose[:3, 3]) < 0.065
    with pytest.raises(RndfError, match="3 target distances for 40"):
        localize_frame(ndf, cloud, query, target, n_iters=0, also=[SurfaceTerm(cloud, dist[:3])], **kw)


def test_pruned_inits_follow_their_unpruned_trajectories_exactly():
    ndf, cloud, query, target = _untrained_field_and_target(60, np.array([0.03, 0.0, 0.05]))
    seen = []
    full = localize_frame(ndf, cloud, query, target, n_inits=6, n_iters=40, lr=5e-3, seed=3)
    pruned = localize_frame(ndf, cloud, query, target, n_inits=6, n_iters=40, lr=5e-3, seed=3,
                            prune_after=10, prune_keep=2, callback=lambda it, X, losses: seen.append(X.shape))
    kept = np.argsort(full.loss_curve[10])[:2]
    dropped = np.setdiff1d(np.arange(6), kept)
    # the kept inits: the same losses and poses at every iteration, to float rounding
    assert np.allclose(pruned.loss_curve[:, kept], full.loss_curve[:, kept], rtol=1e-5, atol=1e-7)
    assert np.allclose(pruned.init_poses[kept], full.init_poses[kept], atol=1e-5)
    # the dropped ones stop where they were at the pruning iteration
    assert np.allclose(pruned.loss_curve[-1, dropped], full.loss_curve[10, dropped], rtol=1e-5, atol=1e-7)
    assert np.allclose(pruned.loss_curve[11:, dropped], pruned.loss_curve[10, dropped])
    assert pruned.best_init in kept and pruned.loss == pytest.approx(full.loss_curve[-1, kept].min(), rel=1e-5)
    assert seen and all(s == (6, 60, 3) for s in seen)      # a recorder still sees every init


def test_a_cosine_step_size_ends_at_lr_final_and_is_constant_without_it():
    offset = np.array([0.03, 0.0, 0.05])
    ndf, cloud, query, target = _untrained_field_and_target(60, offset)
    steps = {}
    for name, lr_final in (("constant", None), ("same", 1e-2), ("cosine", 1e-3)):
        seen = []

        def record(it, X, losses, seen=seen):
            seen.append(X[:, 0].clone())      # the first query point of every init, per iteration
        res = localize_frame(ndf, cloud, query, target, n_inits=4, n_iters=40, lr=1e-2, seed=3,
                             lr_final=lr_final, callback=record, prune_after=20, prune_keep=2)
        steps[name] = (res, torch.stack(seen))
    a, b = steps["constant"][0], steps["same"][0]
    assert np.array_equal(a.init_poses, b.init_poses), "lr_final = lr is the constant step size"
    moves = lambda X: (X[1:] - X[:-1]).norm(dim=-1).max(dim=-1).values  # noqa: E731 - largest move per iteration
    cos, const = moves(steps["cosine"][1]), moves(steps["constant"][1])
    assert torch.allclose(cos[:2], const[:2], rtol=0.05)          # the same steps at the start
    assert cos[-5:].max() < 0.35 * const[-5:].max()                 # ten times smaller at the end


def test_pruning_in_stages_keeps_the_best_at_each_stage():
    ndf, cloud, query, target = _untrained_field_and_target(60, np.array([0.03, 0.0, 0.05]))
    alive = []

    def record(it, X, losses):
        alive.append(int(np.isfinite(losses.numpy()).sum()))
    staged = localize_frame(ndf, cloud, query, target, n_inits=8, n_iters=30, lr=5e-3, seed=3,
                            prune_after=[5, 15], prune_keep=[4, 2])
    once = localize_frame(ndf, cloud, query, target, n_inits=8, n_iters=30, lr=5e-3, seed=3,
                          prune_after=5, prune_keep=4)
    frozen = lambda res, it: np.flatnonzero(res.loss_curve[-1] == res.loss_curve[it])  # noqa: E731
    assert len(frozen(once, 5)) == 4                      # four stopped at iteration 5
    assert set(frozen(once, 5)) <= set(frozen(staged, 5)) and len(frozen(staged, 15)) == 6
    # up to the second pruning the staged run is the single-stage one
    assert np.allclose(staged.loss_curve[:16], once.loss_curve[:16], rtol=1e-5, atol=1e-7)
    survivors = np.setdiff1d(np.arange(8), frozen(staged, 15))
    assert len(survivors) == 2 and set(survivors) == set(np.argsort(once.loss_curve[15])[:2])
    for after, keep, match in (([5, 15], [4], "one length"), ([5, 5], [4, 2], "distinct"), ([5], [0], "at least one")):
        with pytest.raises(RndfError, match=match):
            localize_frame(ndf, cloud, query, target, n_iters=1, prune_after=after, prune_keep=keep)


def _frame_field():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8,
                        normalize_scale=True, normalize_latent=True, frame_head=True)).eval()
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(300, 3)) * [0.05, 0.03, 0.08]
    query = rng.normal(size=(40, 3)) * 0.02
    return ndf, cloud, query - query.mean(0)


def test_the_predicted_frame_is_a_rigid_pose_that_moves_with_the_cloud():
    from rndf.inference.localize import predicted_frame

    ndf, cloud, _ = _frame_field()
    G = np.eye(4)
    G[:3, :3], G[:3, 3] = Rotation.random(random_state=4).as_matrix(), [0.4, -0.1, 0.7]
    frames = []
    for pts in (cloud, cloud @ G[:3, :3].T + G[:3, 3]):
        frames.append(predicted_frame(ndf, ndf.encode(torch.tensor(pts[None], dtype=torch.float32))))
    F, F_moved = frames
    assert np.allclose(F[:3, :3].T @ F[:3, :3], np.eye(3), atol=1e-6) and np.linalg.det(F[:3, :3]) > 0
    assert np.allclose(F_moved, G @ F, atol=2e-3)          # float32 encoder
    bare = NDF(NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8), "mug")
    with pytest.raises(RndfError, match="mug NDF has none"):
        predicted_frame(bare, bare.encode(torch.tensor(cloud[None], dtype=torch.float32)))


def test_frame_inits_start_the_query_set_where_the_frame_puts_it():
    """On a moved cloud, a pose given in the predicted frame is the first init, for the whole
    query set and for a subset of it (`n_query`), whose own origin is elsewhere."""
    from rndf.inference.localize import predicted_frame
    from rndf.inference.relation import LocalizeSettings, localize

    ndf, cloud, query = _frame_field()
    G = np.eye(4)
    G[:3, :3], G[:3, 3] = Rotation.random(random_state=5).as_matrix(), [0.2, 0.3, -0.5]
    moved = cloud @ G[:3, :3].T + G[:3, 3]
    target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                             torch.tensor(query[None], dtype=torch.float32))[0].detach().numpy()
    F = predicted_frame(ndf, ndf.encode(torch.tensor(moved[None], dtype=torch.float32)))
    Q = np.eye(4)
    Q[:3, :3], Q[:3, 3] = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix(), [0.01, 0.02, -0.03]
    res = localize_frame(ndf, moved, query, target, n_inits=3, n_iters=0, frame_inits=Q[None])
    assert np.allclose(res.init_poses[0], F @ Q, atol=1e-5)
    for n_query in (None, 15):
        s = LocalizeSettings(n_inits=3, n_iters=0, n_points=300, n_query=n_query, frame_inits=1)
        got = localize(ndf, moved, query, target, s, seed=0, frames=np.stack([Q, np.eye(4)]))
        assert np.allclose(got.init_poses[0], F @ Q, atol=1e-5), n_query
    with pytest.raises(RndfError, match="attach_only=true"):
        localize(ndf, moved, query, target, s, seed=0, frames=None)

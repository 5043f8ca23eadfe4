"""The relation energy: pose algebra, augmentation determinism, training through the unrolled
refinement, release files and their errors, test-time refinement."""

from __future__ import annotations

import types

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from rndf.data.ebm_samples import AugmentConfig, EBMSamples, PerturbationConfig, augment_scene, perturbation
from rndf.errors import RndfError
from rndf.inference.refine import RefineSettings, refine_relation
from rndf.models import NDF, NDFConfig
from rndf.models.ebm import EBMConfig, Refiner, RelationEnergy, euler_matrix, motion_matrix, move
from rndf.models.ebm_train import EBMModule, chamfer, check_energy_fits, load_ebm, penetration, save_ebm

TINY = NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                 normalize_scale=True, normalize_latent=True)


def _demo(rng):
    parent = rng.normal(size=(600, 3)) * [0.05, 0.05, 0.1]
    child = rng.normal(size=(300, 3)) * 0.02 + [0.08, 0.0, 0.1]
    return types.SimpleNamespace(parent_final_cloud=parent, child_final_cloud=child,
                                 placed_clouds=lambda source="final": (parent, child))


def test_motion_matrix_is_the_rigid_motion_that_move_applies():
    torch.manual_seed(0)
    r, t = torch.randn(4, 3) * 0.3, torch.randn(4, 3) * 0.05
    R = euler_matrix(r)
    assert torch.allclose(R @ R.transpose(1, 2), torch.eye(3).expand(4, 3, 3), atol=1e-6)
    assert torch.allclose(torch.linalg.det(R), torch.ones(4), atol=1e-6)
    pts = torch.randn(4, 10, 3)
    pivot = pts.mean(1, keepdim=True)
    T = motion_matrix(pivot, t, r)
    assert torch.allclose(move(pts, pivot, t, r), pts @ T[:, :3, :3].transpose(1, 2) + T[:, None, :3, 3], atol=1e-6)
    assert torch.allclose(move(pts, pivot, t, r).mean(1), pivot[:, 0] + t, atol=1e-6)   # about the centroid


def test_samples_are_deterministic_augmented_and_perturbed_within_bounds():
    rng = np.random.default_rng(0)
    cfg = AugmentConfig(n_parent_points=400, n_child_points=64, occlusion_p=1.0, cut_p=1.0)
    ds = EBMSamples([_demo(rng)], cfg, 10, seed=3)
    a, b = ds[4], EBMSamples([_demo(np.random.default_rng(0))], cfg, 10, seed=3)[4]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(ds[5]["child_true"], a["child_true"])
    assert a["parent"].shape == (400, 3) and a["child_start"].shape == (64, 3)
    shift = (a["child_start"].mean(0) - a["child_true"].mean(0)).abs()
    assert (shift <= PerturbationConfig().max_translation + 1e-6).all() and shift.norm() > 0
    p, c = augment_scene(*(np.asarray(x) for x in (_demo(rng).parent_final_cloud, _demo(rng).child_final_cloud)),
                         cfg, np.random.default_rng(1))
    assert np.isfinite(p).all() and np.isfinite(c).all()


def test_hold_samples_are_scaled_down_and_off_by_default_draws_nothing_more():
    off = PerturbationConfig()
    rng, ref = np.random.default_rng(2), np.random.default_rng(2)
    R, t = perturbation(off, rng)
    angles, shift = np.deg2rad(ref.uniform(-15, 15, 3)), ref.uniform(-0.05, 0.05, 3)
    assert np.allclose(R, Rotation.from_euler("xyz", angles).as_matrix()) and np.allclose(t, shift)
    assert rng.uniform() == ref.uniform()   # the same draws as before the option, and no more
    hold = PerturbationConfig(hold_fraction=1.0, hold_scale=0.1)
    for seed in range(20):
        R, t = perturbation(hold, np.random.default_rng(seed))
        assert (np.abs(t) <= 0.005 + 1e-12).all()
        assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) <= 1.5 * np.sqrt(3) + 1e-9
    half = PerturbationConfig(hold_fraction=0.5)
    small = [np.abs(perturbation(half, np.random.default_rng(s))[1]).max() <= 0.005 for s in range(200)]
    assert 0.35 < np.mean(small) < 0.65
    with pytest.raises(RndfError, match="hold_fraction"):   # when the config is built, before training
        PerturbationConfig(hold_fraction=1.5)


class _CoordinateRefiner(Refiner):
    """The refiner with coordinates relative to the parent's centroid in place of descriptors:
    a relation an energy can certainly learn, to test the unrolled training itself."""

    def energy_of(self, enc, points, child_desc):
        return self.energy(10 * (points - enc), child_desc)


def test_training_through_the_unrolled_refinement_learns_to_undo_the_perturbation():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    aug = AugmentConfig(n_parent_points=300, n_child_points=48, occlusion_p=0.0, cut_p=0.0, scale_spread=0.0,
                        skew=0.0, noise_std=0.0)
    motion = PerturbationConfig(max_rotation_deg=0.0, max_translation=0.04)
    demo = _demo(rng)
    energy = RelationEnergy(EBMConfig(n_points=48, steps=3), 3, 3)
    refiner = _CoordinateRefiner(energy, None)
    opt = torch.optim.Adam(energy.parameters(), lr=1e-3)

    def refine(batch, create_graph):
        centred = 10 * (batch["child_start"] - batch["child_start"].mean(1, keepdim=True))
        if not bool(energy.fitted):
            energy.fit_input_scale(10 * (batch["child_start"] - batch["parent"].mean(1, keepdim=True)), centred)
        return refiner.run(batch["parent"].mean(1, keepdim=True), batch["child_start"], centred,
                           create_graph=create_graph)[3]

    held_out = next(iter(torch.utils.data.DataLoader(EBMSamples([demo], aug, 16, seed=99, motion=motion), batch_size=16)))
    start = float(chamfer(held_out["child_start"], held_out["child_true"]).mean())
    for batch in torch.utils.data.DataLoader(EBMSamples([demo], aug, 200 * 8, seed=0, motion=motion), batch_size=8):
        trail = refine(batch, True)
        loss = torch.stack([chamfer(p, batch["child_true"]) for p in trail[1:]]).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = float(chamfer(refine(held_out, False)[-1], held_out["child_true"]).mean())
    assert after < 0.5 * start, (start, after)


def test_one_training_step_on_ndf_descriptors_updates_the_energy_only():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    module = EBMModule(NDF(TINY, "a"), NDF(TINY, "b"), EBMConfig(n_points=32, steps=2), lr=1e-3, max_steps=1)
    batch = next(iter(torch.utils.data.DataLoader(
        EBMSamples([_demo(rng)], AugmentConfig(n_parent_points=200, n_child_points=32), 4, seed=0), batch_size=4)))
    _, _, trail = module._refine(batch, create_graph=True)
    loss = torch.stack([chamfer(p, batch["child_true"]) for p in trail[1:]]).mean()
    loss.backward()
    assert torch.isfinite(loss) and bool(module.energy.fitted)
    assert module.energy.point_mlp[0].weight.grad.abs().sum() > 0 and module.energy.log_gain.grad is not None
    assert all(p.grad is None for p in (*module.parent_ndf.parameters(), *module.child_ndf.parameters()))


def test_release_file_round_trip_and_errors(tmp_path):
    torch.manual_seed(0)
    parent, child = NDF(TINY, "mug"), NDF(TINY, "bowl")
    module = EBMModule(parent, child, EBMConfig(n_points=32, steps=2), 1e-3, 1)
    path = tmp_path / "ebm_bowl_on_mug.ckpt"
    save_ebm(path, module.energy, "bowl_on_mug", "mug", "bowl", {}, {}, {}, {})
    energy, meta = load_ebm(path, task="bowl_on_mug")
    assert torch.equal(energy.out.weight, module.energy.out.weight)
    check_energy_fits(meta, parent, child)
    with pytest.raises(RndfError, match="not 'mug_on_rack'"):
        load_ebm(path, task="mug_on_rack")
    with pytest.raises(RndfError, match="needs a mug NDF"):
        check_energy_fits(meta, NDF(TINY, "rack"), child)
    wide = NDF(NDFConfig(encoder_width=8, latent_dim=16, decoder_width=24, n_blocks=1, knn=8), "mug")
    with pytest.raises(RndfError, match="retrain it"):
        check_energy_fits(meta, wide, child)
    # the same size, another file than the one it was trained on
    parent.metadata = {"checkpoint_sha256": "a" * 64}
    trained = {**meta, "config": {"parent_checkpoint": "p.ckpt"}, "inputs": {"p.ckpt": "a" * 64}}
    check_energy_fits(trained, parent, child)
    parent.metadata = {"checkpoint_sha256": "b" * 64}
    with pytest.raises(RndfError, match="trained on p.ckpt as the parent mug NDF"):
        check_energy_fits(trained, parent, child)
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(path.read_bytes()[:200])
    with pytest.raises(RndfError, match="bad.ckpt"):
        load_ebm(bad)

    rng = np.random.default_rng(0)
    demo = _demo(rng)
    T_B = np.eye(4)
    T_B[:3, 3] = [0.01, 0.0, 0.0]
    res = refine_relation(energy, parent.eval(), child.eval(), demo.parent_final_cloud, demo.child_final_cloud,
                          T_B, RefineSettings(steps=3, n_parent_points=200))
    assert len(res.energies) == 4 and np.isfinite(res.T_B).all()
    assert np.allclose(res.T_B, res.correction @ T_B)
    centre = (np.asarray(demo.child_final_cloud) + T_B[:3, 3]).mean(0)
    assert res.shift_m >= 0 and res.rotation_deg >= 0
    assert np.linalg.norm(res.correction[:3, :3] @ centre + res.correction[:3, 3] - centre) < res.shift_m + 0.01
    assert np.allclose(res.T_B[:3, :3] @ res.T_B[:3, :3].T, np.eye(3), atol=1e-6)
    with pytest.raises(RndfError, match="child point cloud"):
        refine_relation(energy, parent, child, demo.parent_final_cloud, np.zeros((0, 3)), T_B)


def test_a_task_scales_the_profile_run_length_and_sets_its_own_perturbation():
    from rndf.models.ebm_train import run_length
    from tests.conftest import compose_config

    bowl = compose_config("train_ebm", ["task=bowl_on_mug"])
    assert run_length(bowl) == (450, pytest.approx(90.0))
    assert bowl.ebm.dof == "rotation" and bowl.perturbation.max_translation == 0.01
    mug = compose_config("train_ebm", ["task=mug_on_rack"])
    assert run_length(mug) == (1000, pytest.approx(25.0))
    assert mug.ebm.dof == "rigid" and mug.perturbation.max_translation == 0.05 and mug.perturbation.hold_fraction == 0.0
    assert run_length(compose_config("train_ebm", ["task=bowl_on_mug", "profile=quick"]))[0] == 2


def test_train_ebm_writes_an_auditable_release(tmp_path, objects_dir, scene_cfg):
    from rndf.lineage import walk
    from rndf.models.ebm_train import train_ebm
    from tests.conftest import bowl_on_mug_demos_and_ndfs, compose_config

    bowl_on_mug_demos_and_ndfs(tmp_path, objects_dir, scene_cfg, TINY)
    cfg = compose_config("train_ebm", [
        "task=bowl_on_mug", "profile=quick", f"demos_dir={tmp_path}/demos", f"run_dir={tmp_path}/run",
        f"parent_checkpoint={tmp_path}/ndf_mug.ckpt", f"child_checkpoint={tmp_path}/ndf_bowl.ckpt",
        f"out_path={tmp_path}/ebm_bowl_on_mug.ckpt", "ebm.n_points=32", "ebm.steps=2",
        "augment.n_parent_points=200", "steps_scale=1.0", "minutes_scale=1.0"])
    metrics = train_ebm(cfg)
    assert metrics["steps"] == 4 and metrics["val/final_chamfer"] > 0
    # validated at steps 2 and 4: the release is the better state, and re-validating it agrees
    assert metrics["released_step"] in (2, 4)
    assert metrics["val/final_chamfer"] == pytest.approx(metrics["best_val_final_chamfer"], abs=1e-6)
    energy, meta = load_ebm(tmp_path / "ebm_bowl_on_mug.ckpt", task="bowl_on_mug")
    assert meta["config"]["profile"]["name"] == "quick" and energy.cfg.n_points == 32
    assert set(meta["inputs"]) == {f"{tmp_path}/ndf_mug.ckpt", f"{tmp_path}/ndf_bowl.ckpt",
                                   f"{tmp_path}/demos/demo_000.mcap", f"{tmp_path}/demos/demo_001.mcap"}
    tree = walk(tmp_path / "ebm_bowl_on_mug.metrics.json")
    assert tree.children[0].kind == "energy" and len(tree.children[0].children) == 4
    assert tree.all_match(), tree.problems()


class _BallParent:
    """A parent whose SDF is a 5 cm ball at the origin."""

    @staticmethod
    def sdf_from(enc, points):
        return points.norm(dim=-1) - 0.05


def test_penetration_is_the_mean_depth_beyond_the_margin():
    points = torch.tensor([[[0.02, 0.0, 0.0], [0.0, 0.049, 0.0], [0.0, 0.0, 0.1]]])
    depth = penetration(_BallParent(), None, points, margin=0.002)
    assert depth.shape == (1,) and float(depth[0]) == pytest.approx((0.03 - 0.002) / 3, rel=1e-5)


def test_the_training_loss_adds_the_weighted_penetration():
    rng = np.random.default_rng(0)
    batch = next(iter(torch.utils.data.DataLoader(
        EBMSamples([_demo(rng)], AugmentConfig(n_parent_points=200, n_child_points=32), 4, seed=0), batch_size=4)))
    losses = {}
    for w in (0.0, 10.0):
        torch.manual_seed(0)
        module = EBMModule(NDF(TINY, "a"), NDF(TINY, "b"), EBMConfig(n_points=32, steps=2), lr=1e-3, max_steps=1,
                           penetration_weight=w, penetration_margin=0.0)
        # every point 10 m deep inside a ball about the parent (an untrained field's sign is arbitrary)
        module.parent_ndf.sdf_from = lambda enc, p: (p - enc.centre).norm(dim=-1) - 10.0
        losses[w] = float(module.training_step(batch, 0))
        enc, _, trail = module._refine(batch, create_graph=False)
        depth = float(torch.stack([module._penetration(enc, p.detach()) for p in trail[1:]]).mean())
    assert depth > 9.0
    assert losses[10.0] == pytest.approx(losses[0.0] + 10.0 * depth, rel=1e-4, abs=1e-7)


def test_refinement_dof_keeps_the_other_part_of_the_motion_fixed():
    torch.manual_seed(0)
    parent, child = NDF(TINY, "mug").eval(), NDF(TINY, "bowl").eval()
    energy = EBMModule(parent, child, EBMConfig(n_points=32, steps=3), 1e-3, 1).energy.eval()
    demo = _demo(np.random.default_rng(1))
    T_B = np.eye(4)
    T_B[:3, 3] = [0.01, 0.0, 0.0]
    run = {dof: refine_relation(energy, parent, child, demo.parent_final_cloud, demo.child_final_cloud, T_B,
                                RefineSettings(steps=3, n_parent_points=200, dof=dof))
           for dof in ("rigid", "rotation", "translation")}
    assert run["rigid"].shift_m > 0 and run["rigid"].rotation_deg > 0
    assert run["rotation"].shift_m == 0 and run["rotation"].rotation_deg > 0
    assert run["translation"].shift_m > 0 and run["translation"].rotation_deg < 1e-6
    assert np.allclose(run["translation"].correction[:3, :3], np.eye(3))
    with pytest.raises(RndfError, match="dof must be one of"):
        refine_relation(energy, parent, child, demo.parent_final_cloud, demo.child_final_cloud, T_B,
                        RefineSettings(steps=1, dof="yaw"))
    # a trust region at test time bounds every step in place of the trained bounds
    small = refine_relation(energy, parent, child, demo.parent_final_cloud, demo.child_final_cloud, T_B,
                            RefineSettings(steps=3, n_parent_points=200, max_step_translation=1e-3,
                                           max_step_rotation=2e-3))
    assert 0 < small.shift_m <= 3e-3 * 3 ** 0.5 + 1e-9
    assert 0 < small.rotation_deg <= np.degrees(3 * 2e-3 * 3 ** 0.5) + 1e-6
    # unset, the refinement moves what the energy was trained to move
    energy.cfg.dof = "rotation"
    as_trained = refine_relation(energy, parent, child, demo.parent_final_cloud, demo.child_final_cloud, T_B,
                                 RefineSettings(steps=3, n_parent_points=200))
    assert np.array_equal(as_trained.T_B, run["rotation"].T_B)

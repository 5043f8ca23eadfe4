"""The Pose Regression baseline: its pose parameterisation, samples, training, release and predictor."""

from __future__ import annotations

import types

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from rndf.baselines.pose_regression import (PoseRegressionConfig, PoseRegressionPredictor, PoseRegressor,
                                            check_encoders_fit, load_pose_regressor, se3_from_output)
from rndf.baselines.pose_regression_train import PoseRegressionModule, embed_samples, pose_regression_samples
from rndf.data.ebm_samples import AugmentConfig
from rndf.errors import RndfError
from rndf.models import NDF, NDFConfig

TINY = NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                 normalize_scale=True, normalize_latent=True)


def _demo(rng):
    parent = rng.normal(size=(600, 3)) * [0.05, 0.05, 0.1] + [0.5, 0.0, 0.1]
    child = rng.normal(size=(300, 3)) * [0.03, 0.01, 0.02] + [0.58, 0.0, 0.15]
    return types.SimpleNamespace(placed_clouds=lambda source="start": (parent, child),
                                 child_start=np.eye(4), child_final=np.eye(4))


def test_a_zero_output_puts_the_child_centroid_on_the_parents_and_turns_by_the_axis_angle():
    c_child, c_parent = torch.tensor([[0.3, -0.1, 0.05]]), torch.tensor([[0.5, 0.2, 0.1]])
    R, t = se3_from_output(torch.zeros(1, 6), c_child, c_parent, 0.1)
    assert torch.allclose(R[0], torch.eye(3)) and torch.allclose(c_child @ R[0].T + t, c_parent)
    out = torch.tensor([[1.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2]])
    R, t = se3_from_output(out, c_child, c_parent, 0.1)
    assert np.allclose(R[0].numpy(), Rotation.from_euler("z", 90, degrees=True).as_matrix(), atol=1e-6)
    # about the child's centroid, then 0.1 m along x from the parent's
    assert torch.allclose(c_child @ R[0].T + t, c_parent + torch.tensor([[0.1, 0.0, 0.0]]), atol=1e-6)


def test_samples_repeat_for_a_seed_and_the_seen_child_is_the_placed_one_moved_rigidly():
    aug = AugmentConfig(n_parent_points=200, n_child_points=100)
    kw = dict(n=6, seed=3, tag="train", n_points=128, n_loss_points=64, upright_fraction=0.5, max_offset=0.2)
    a = pose_regression_samples([_demo(np.random.default_rng(0))], aug, **kw)
    b = pose_regression_samples([_demo(np.random.default_rng(0))], aug, **kw)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert a["parent"].shape == (6, 128, 3) and a["child_loss"].shape == (6, 64, 3)
    for seen, placed in zip(a["child_loss"].astype(float), a["child_placed"].astype(float)):
        d = lambda x: np.linalg.norm(x[:, None] - x[None], axis=-1)
        assert np.allclose(d(seen), d(placed), atol=1e-5)        # the same points, rigidly moved
        assert np.linalg.norm(seen.mean(0) - placed.mean(0)) > 1e-3 or not np.allclose(seen, placed)
    other = pose_regression_samples([_demo(np.random.default_rng(0))], aug, **{**kw, "seed": 4})
    assert not np.array_equal(a["parent"], other["parent"])


def test_the_regressor_learns_a_fixed_relation_and_the_release_round_trips(tmp_path):
    torch.manual_seed(0)
    parent_ndf, child_ndf = NDF(TINY, "rack"), NDF(TINY, "mug")
    aug = AugmentConfig(n_parent_points=200, n_child_points=100, occlusion_p=0.0, cut_p=0.0)
    kw = dict(tag="train", n_points=128, n_loss_points=64, upright_fraction=1.0, max_offset=0.1)
    train = embed_samples(pose_regression_samples([_demo(np.random.default_rng(0))], aug, 256, 0, **kw),
                          parent_ndf, child_ndf)
    model = PoseRegressor(PoseRegressionConfig(hidden=64), train.tensors[0].shape[1], train.tensors[1].shape[1])
    module = PoseRegressionModule(model, 3e-3, 300)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    loader = torch.utils.data.DataLoader(train, batch_size=32, shuffle=True, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        start = float(module._chamfer(train.tensors).mean())
    for _ in range(25):
        for batch in loader:
            opt.zero_grad()
            module._chamfer(batch).mean().backward()
            opt.step()
    with torch.no_grad():
        assert float(module._chamfer(train.tensors).mean()) < 0.6 * start
    from rndf.baselines.pose_regression import save_pose_regressor

    path = tmp_path / "pose_regression_mug_on_rack.ckpt"
    inputs = {"p.ckpt": "a" * 64, "c.ckpt": "b" * 64}
    save_pose_regressor(path, model, "mug_on_rack", "rack", "mug",
                        {"parent_checkpoint": "p.ckpt", "child_checkpoint": "c.ckpt"}, inputs, {}, {})
    loaded, meta = load_pose_regressor(path, task="mug_on_rack")
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), loaded.state_dict().values()))
    with pytest.raises(RndfError, match="trained for task 'mug_on_rack', not 'bowl_on_mug'"):
        load_pose_regressor(path, task="bowl_on_mug")
    parent_ndf.metadata, child_ndf.metadata = {"checkpoint_sha256": "a" * 64}, {"checkpoint_sha256": "c" * 64}
    with pytest.raises(RndfError, match="trained on the embeddings of c.ckpt"):
        check_encoders_fit(meta, parent_ndf, child_ndf, str(path))
    # the predictor: one forward pass on the observed clouds, a rigid T_B, the same for the same seed
    demo = _demo(np.random.default_rng(1))
    parent, child = demo.placed_clouds()
    predictor = PoseRegressionPredictor(loaded, parent_ndf.eval(), child_ndf.eval(), torch.device("cpu"))
    obs = types.SimpleNamespace(parent_points=parent, child_points=child + [0.0, 0.2, 0.0], seed=5)
    first, again = predictor.predict(obs), predictor.predict(obs)
    assert np.array_equal(first.T_B, again.T_B)
    assert np.allclose(first.T_B[:3, :3] @ first.T_B[:3, :3].T, np.eye(3), atol=1e-6)


def test_a_missing_release_is_a_clear_error(tmp_path):
    with pytest.raises(RndfError, match=r"does not exist; train it \(python -m pipelines.train_pose_regression"):
        load_pose_regressor(tmp_path / "none.ckpt")


def test_the_stage_trains_from_demos_and_an_evaluation_runs_it(tmp_path, objects_dir, scene_cfg):
    import json

    from rndf.baselines.pose_regression_train import train_pose_regression
    from rndf.evaluation.runner import evaluate
    from rndf.io import sha256_file
    from tests.conftest import bowl_on_mug_demos_and_ndfs, compose_config

    bowl_on_mug_demos_and_ndfs(tmp_path, objects_dir, scene_cfg, TINY)
    ndfs = [f"parent_checkpoint={tmp_path}/ndf_mug.ckpt", f"child_checkpoint={tmp_path}/ndf_bowl.ckpt"]
    cfg = compose_config("train_pose_regression", [
        "task=bowl_on_mug", "profile=quick", f"demos_dir={tmp_path}/demos", f"run_dir={tmp_path}/run",
        f"out_path={tmp_path}/pose_regression_bowl_on_mug.ckpt", "model_config.n_points=128",
        "augment.n_parent_points=200", "progress_bar=false", *ndfs])
    metrics = train_pose_regression(cfg)
    assert metrics["steps"] == 4 and metrics["val/chamfer"] > 0 and metrics["released_step"] in (2, 4)
    _, meta = load_pose_regressor(tmp_path / "pose_regression_bowl_on_mug.ckpt", task="bowl_on_mug")
    assert meta["inputs"][f"{tmp_path}/ndf_mug.ckpt"] == sha256_file(tmp_path / "ndf_mug.ckpt")
    ev = compose_config("evaluate", [
        "task=bowl_on_mug", "method=pose_regression", "eval.n_trials=1", f"objects_dir={objects_dir}",
        f"eval.out_dir={tmp_path}/eval", f"eval.pose_regression={tmp_path}/pose_regression_bowl_on_mug.ckpt",
        *[f"eval.{n}" for n in ndfs], "eval.threads=1"])
    m = evaluate(ev)
    assert m["method"] == "pose_regression" and m["n_trials"] == 1 and m["errors"] == 0
    rec = json.loads((tmp_path / "eval" / "trials.jsonl").read_text().splitlines()[0])
    assert "rotation_deg" in json.dumps(rec)


def test_upright_samples_show_the_child_standing_as_at_its_demo_start():
    """A child placed lying down (its start's z along world x, as a hung mug lies tilted) is seen
    standing, elongated along z, in the upright share of the samples."""
    rng = np.random.default_rng(0)
    parent = rng.normal(size=(600, 3)) * [0.05, 0.05, 0.1] + [0.5, 0.0, 0.1]
    child = rng.normal(size=(300, 3)) * [0.06, 0.01, 0.01] + [0.58, 0.0, 0.15]   # long along x, placed
    final = np.eye(4)
    final[:3, :3] = Rotation.from_euler("y", 90, degrees=True).as_matrix()     # start z -> world x
    demo = types.SimpleNamespace(placed_clouds=lambda source="start": (parent, child),
                                 child_start=np.eye(4), child_final=final)
    aug = AugmentConfig(n_parent_points=200, n_child_points=200, scale_spread=0.0, skew=0.0, occlusion_p=0.0,
                        cut_p=0.0, noise_std=0.0)
    s = pose_regression_samples([demo], aug, 8, 0, "train", 128, 64, upright_fraction=1.0, max_offset=0.1)
    for seen, placed in zip(s["child"], s["child_placed"]):
        spread = seen.std(0)
        assert spread[2] > 3 * max(spread[0], spread[1]), spread        # standing: long along z
        assert placed.std(0)[2] < placed.std(0)[:2].max()               # the target still lies down

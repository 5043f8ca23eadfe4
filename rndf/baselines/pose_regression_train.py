"""Training of the Pose Regression baseline (`rndf.baselines.pose_regression`) on a task's demos.

A sample is one demo's placed configuration augmented as the relation energy's samples are
(`rndf.data.ebm_samples.augment_scene`: scale, skew, occlusion, cuts, noise), then the scene turned
by a random rotation about the parent's centroid (`upright_fraction` of them about the vertical
only, the rest anywhere in SO(3)), and the child observed apart from it, moved up to `max_offset`
away and turned about its centroid: `upright_fraction` of them standing as at the demo's start
at a random yaw (the upright trials), the rest anywhere. The target is the placed child.
The encoders are frozen, so the embeddings of every sample are computed once, before the MLP trains.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import LearningRateMonitor
from lightning.pytorch.loggers import CSVLogger
from omegaconf import DictConfig
from scipy.spatial.transform import Rotation
from torch.utils.data import DataLoader, TensorDataset

from rndf.baselines.pose_regression import PoseRegressor, embedding, resample, save_pose_regressor
from rndf.config_store import settings_of, to_plain
from rndf.errors import RndfError
from rndf.io import rng_for, sha256_file, write_json
from rndf.models.ebm_train import chamfer


def _turn(rng: np.random.Generator, upright_fraction: float) -> np.ndarray:
    if rng.uniform() < upright_fraction:
        return Rotation.from_euler("z", rng.uniform(0, 2 * np.pi)).as_matrix()
    return Rotation.random(random_state=rng).as_matrix()


def pose_regression_samples(demos, aug, n: int, seed: int, tag: str, n_points: int, n_loss_points: int,
                            upright_fraction: float, max_offset: float, clouds_from: str = "start"
                            ) -> dict[str, np.ndarray]:
    """`n` deterministic samples: parent and observed child clouds (n_points each), the child's
    loss points as observed and as placed (n_loss_points)."""
    from rndf.data.ebm_samples import augment_scene

    if not demos:
        raise RndfError("no demonstrations to train the pose regression on")
    placed = [tuple(np.asarray(c, float) for c in d.placed_clouds(clouds_from)) for d in demos]
    # the rotation from the child's placed orientation back to its demo start (standing on the table)
    to_start = [np.asarray(d.child_start, float)[:3, :3] @ np.asarray(d.child_final, float)[:3, :3].T for d in demos]
    out = {k: [] for k in ("parent", "child", "child_loss", "child_placed")}
    for i in range(n):
        rng = rng_for(seed, "pose_regression", tag, i)
        k = int(rng.integers(len(placed)))
        parent, child = augment_scene(*placed[k], aug, rng)
        origin = parent.mean(0)
        turn = _turn(rng, upright_fraction)
        parent, child = (parent - origin) @ turn.T + origin, (child - origin) @ turn.T + origin
        centre = child.mean(0)
        offset = rng.uniform(-max_offset, max_offset, 3) * [1.0, 1.0, 0.3]
        if rng.uniform() < upright_fraction:    # standing as at the demo's start, at a random yaw
            seen_turn = _turn(rng, 1.0) @ to_start[k] @ turn.T
        else:
            seen_turn = Rotation.random(random_state=rng).as_matrix()
        seen = (child - centre) @ seen_turn.T + centre + offset
        loss_idx = rng.choice(len(child), n_loss_points, replace=len(child) < n_loss_points)
        out["parent"].append(resample(parent, n_points, rng))
        out["child"].append(resample(seen, n_points, rng))
        out["child_loss"].append(seen[loss_idx])
        out["child_placed"].append(child[loss_idx])
    return {k: np.stack(v).astype(np.float32) for k, v in out.items()}


def embed_samples(samples: dict, parent_ndf, child_ndf, batch: int = 64) -> TensorDataset:
    """(parent embedding, child embedding, parent centroid, child centroid, child loss points as
    observed, as placed) per sample, the frozen encoders run once."""
    cols = [[] for _ in range(4)]
    for a in range(0, len(samples["parent"]), batch):
        p = torch.from_numpy(samples["parent"][a:a + batch])
        c = torch.from_numpy(samples["child"][a:a + batch])
        for col, value in zip(cols, (embedding(parent_ndf, p), embedding(child_ndf, c), p.mean(1), c.mean(1))):
            col.append(value)
    return TensorDataset(*[torch.cat(col) for col in cols], torch.from_numpy(samples["child_loss"]),
                         torch.from_numpy(samples["child_placed"]))


class PoseRegressionModule(L.LightningModule):
    def __init__(self, model: PoseRegressor, lr: float, max_steps: int):
        super().__init__()
        self.model, self.lr, self.max_steps = model, float(lr), int(max_steps)
        self.best = {"chamfer": math.inf, "step": -1, "state": None}
        self._val: list[float] = []

    def _chamfer(self, batch) -> torch.Tensor:
        emb_p, emb_c, centre_p, centre_c, seen, placed = batch
        R, t = self.model.motion(emb_p, emb_c, centre_p, centre_c)
        return chamfer(seen @ R.transpose(1, 2) + t[:, None], placed)

    def training_step(self, batch, batch_idx):
        loss = self._chamfer(batch).mean()
        self.log("train/chamfer", loss, batch_size=len(batch[0]))
        return loss

    def validation_step(self, batch, batch_idx):
        value = self._chamfer(batch).mean()
        self._val.append(float(value))
        self.log("val/chamfer", value, batch_size=len(batch[0]))

    def on_validation_epoch_end(self):
        if self._val:
            value = sum(self._val) / len(self._val)
            if value < self.best["chamfer"]:
                self.best = {"chamfer": value, "step": int(self.global_step),
                             "state": {k: v.detach().clone() for k, v in self.model.state_dict().items()}}
        self._val = []

    def configure_optimizers(self):
        opt = torch.optim.Adam(self.model.parameters(), lr=self.lr)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, self.max_steps), eta_min=0.05 * self.lr)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}


def train_pose_regression(cfg: DictConfig) -> dict:
    """Train the pose regression of `cfg.task` on its demos; returns the release metrics."""
    from rndf.devices import trainer_settings
    from rndf.models.ebm_train import relation_inputs
    from rndf.provenance import git_revision

    t0 = time.perf_counter()
    provenance = git_revision()
    task, parent, child, demos, demo_paths = relation_inputs(cfg)
    tc = cfg.profile.train_pose_regression
    for ndf in (parent, child):
        for p in ndf.parameters():
            p.requires_grad_(False)
    model_cfg, aug = settings_of("pose_regression", cfg.model_config), settings_of("augment", cfg.augment)
    s = cfg.samples
    datasets = {}
    for tag, n, seed in (("train", int(tc.n_samples), int(cfg.seed)), ("val", int(tc.n_val_samples), int(cfg.seed) + 1)):
        samples = pose_regression_samples(demos, aug, n, seed, tag, model_cfg.n_points, int(s.n_loss_points),
                                          float(s.upright_fraction), float(s.max_offset), str(cfg.clouds_from))
        datasets[tag] = embed_samples(samples, parent, child)
    dims = datasets["train"].tensors[0].shape[1], datasets["train"].tensors[1].shape[1]
    model = PoseRegressor(model_cfg, *dims)
    steps = int(tc.max_steps)
    module = PoseRegressionModule(model, float(tc.lr), steps)
    trainer = L.Trainer(max_steps=steps, max_time={"minutes": float(tc.max_minutes)},
                        val_check_interval=int(tc.val_every), check_val_every_n_epoch=None,
                        logger=CSVLogger(cfg.run_dir, name="logs"), enable_progress_bar=bool(cfg.progress_bar),
                        callbacks=[LearningRateMonitor(logging_interval="step")], enable_model_summary=False,
                        enable_checkpointing=False, log_every_n_steps=int(tc.log_every),
                        **trainer_settings(cfg.trainer), deterministic=True, num_sanity_val_steps=0)
    batch = int(tc.batch_size)
    generator = torch.Generator().manual_seed(int(cfg.seed))
    trainer.fit(module, DataLoader(datasets["train"], batch_size=batch, shuffle=True, drop_last=True,
                                   generator=generator),
                DataLoader(datasets["val"], batch_size=batch))
    last_step = int(trainer.global_step)
    val_loader = DataLoader(datasets["val"], batch_size=batch)
    trainer.validate(module, val_loader, verbose=False)       # the last state is a candidate too
    if module.best["state"] is not None:
        model.load_state_dict(module.best["state"])
    val = trainer.validate(module, val_loader, verbose=False)[0]
    metrics = {"val/chamfer": float(val["val/chamfer"]), "steps": last_step, "released_step": module.best["step"],
               "train_minutes": (time.perf_counter() - t0) / 60}
    inputs = {p: sha256_file(p) for p in [cfg.parent_checkpoint, cfg.child_checkpoint, *map(str, demo_paths)]}
    if trainer.is_global_zero:
        save_pose_regressor(cfg.out_path, model, task.name, task.parent, task.child,
                            to_plain(cfg), inputs, provenance, metrics)
        write_json(Path(cfg.out_path).with_suffix(".metrics.json"), metrics)
        from rndf.models.curves import write_curve

        write_curve(Path(cfg.run_dir) / "logs", Path(cfg.out_path).with_suffix(".train.csv"))
    return metrics

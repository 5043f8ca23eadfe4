"""train(cfg): fit one category's NDF with Lightning, resumable, then export the release file."""

from __future__ import annotations

import time
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger
from omegaconf import DictConfig, OmegaConf
from torch.utils.data import DataLoader

from rndf.data.ndf_dataset import NDFShards
from rndf.io import sha256_file, write_json
from rndf.models.checkpoint import save_ndf
from rndf.models.lit import NDFModule
from rndf.provenance import git_revision


class _EpochSeeder(L.Callback):
    def on_train_epoch_start(self, trainer, pl_module):
        trainer.train_dataloader.dataset.epoch = trainer.current_epoch


def train(cfg: DictConfig) -> dict:
    """Train (or resume) the NDF of `cfg.category.name`; returns the release metrics."""
    t_start = time.perf_counter()
    torch.set_num_threads(int(cfg.threads))
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    tc = cfg.profile.train_ndf
    data_dir = Path(cfg.data_dir)
    train_set = NDFShards(data_dir, "train", tc.n_points, tc.n_query, seed=int(cfg.seed))
    val_set = NDFShards(data_dir, "test", tc.n_points, tc.n_query, seed=int(cfg.seed) + 1)
    train_loader = DataLoader(train_set, batch_size=tc.batch_size, shuffle=True, drop_last=True,
                              generator=torch.Generator().manual_seed(int(cfg.seed)))
    val_loader = DataLoader(val_set, batch_size=tc.batch_size)

    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    optim = {"lr": tc.lr, "max_steps": tc.max_steps, "warmup_steps": tc.warmup_steps,
             "final_lr_fraction": tc.final_lr_fraction}
    module = NDFModule(model_cfg, optim, {"clip": tc.sdf_clip}, cfg.category.name)

    run_dir = Path(cfg.run_dir)
    ckpt_cb = ModelCheckpoint(dirpath=run_dir / "checkpoints", save_last=True, save_top_k=0,
                              every_n_train_steps=int(tc.checkpoint_every))
    trainer = L.Trainer(
        max_steps=int(tc.max_steps), max_time={"minutes": float(tc.max_minutes)},
        val_check_interval=int(tc.val_every), check_val_every_n_epoch=None,
        limit_val_batches=int(tc.val_batches), logger=CSVLogger(run_dir, name="logs"),
        callbacks=[ckpt_cb, _EpochSeeder()], enable_progress_bar=False, enable_model_summary=False,
        log_every_n_steps=int(tc.log_every), accelerator="cpu", devices=1, deterministic=True,
        num_sanity_val_steps=0)
    last = run_dir / "checkpoints" / "last.ckpt"
    resume = str(last) if (cfg.resume and last.is_file()) else None
    trainer.fit(module, train_loader, val_loader, ckpt_path=resume)
    trainer.save_checkpoint(last)

    val = trainer.validate(module, val_loader, verbose=False)[0]
    metrics = {k: float(v) for k, v in val.items()}
    metrics.update(steps=int(trainer.global_step), train_minutes_this_run=(time.perf_counter() - t_start) / 60)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    save_ndf(cfg.release_path, module.ndf, resolved, sha256_file(data_dir / "manifest.json"),
             git_revision(), metrics)
    write_json(Path(cfg.release_path).with_suffix(".metrics.json"), metrics)
    return metrics

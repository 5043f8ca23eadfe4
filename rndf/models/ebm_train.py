"""Training and release files of a task's relation energy (spec A3).

`EBMModule` trains `RelationEnergy` through the unrolled refinement: a batch of augmented demo
configurations with the child perturbed, `steps` gradient steps on the energy (kept in the
autograd graph), and the loss = mean over the steps of the Chamfer distance between the refined
and the true child clouds (Chamfer, so that a symmetric child turned about its axis is not
penalised), plus, with `penetration_weight` > 0, the mean depth of the refined child points
inside the parent (the parent NDF's SDF, beyond a margin for its own error): Chamfer alone does
not tell a refinement that sinks the handle 1 cm into the peg from one that leaves it 1 cm off
the peg, and the success check does. Both NDFs are frozen.

`train_ebm(cfg)` is the pure entry point (`pipelines.train_ebm` wraps it): it writes
`models/ebm_<task>.ckpt` with the config, the EBM config, the sha256 of both NDF checkpoints and
of every demo (`inputs`, walked by `pipelines.lineage`) and the git revision.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.callbacks import LearningRateMonitor
from lightning.pytorch.loggers import CSVLogger
from omegaconf import DictConfig
from torch.utils.data import DataLoader

from rndf.config_store import settings_of, to_plain
from rndf.errors import RndfError
from rndf.io import atomic_path, sha256_file, write_json
from rndf.models.ebm import EBMConfig, Refiner, RelationEnergy
from rndf.models.ndf import NDF

EBM_FORMAT = "rndf-ebm/1"


def chamfer(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, M, 3), (B, K, 3) -> (B,) symmetric mean nearest-neighbour distance (metres)."""
    d = torch.cdist(a, b)
    return 0.5 * (d.min(dim=2).values.mean(1) + d.min(dim=1).values.mean(1))


def penetration(parent_ndf: NDF, enc, points: torch.Tensor, margin: float) -> torch.Tensor:
    """(B,) mean depth (metres) of `points` (B, M, 3) inside the parent encoded as `enc`, counted
    from `margin` inside its surface."""
    return torch.relu(-parent_ndf.sdf_from(enc, points) - margin).mean(dim=1)


def _frozen(ndf: NDF) -> NDF:
    for p in ndf.parameters():
        p.requires_grad_(False)
    return ndf.eval()


class EBMModule(L.LightningModule):
    def __init__(self, parent_ndf: NDF, child_ndf: NDF, cfg: EBMConfig, lr: float, max_steps: int,
                 penetration_weight: float = 0.0, penetration_margin: float = 0.002):
        super().__init__()
        self.penetration_weight, self.penetration_margin = float(penetration_weight), float(penetration_margin)
        self.parent_ndf, self.child_ndf = _frozen(parent_ndf), _frozen(child_ndf)
        self.energy = RelationEnergy(cfg, parent_ndf.descriptor_dim, child_ndf.descriptor_dim)
        self.refiner = Refiner(self.energy, self.parent_ndf)
        self.lr, self.max_steps = lr, max_steps
        # the validation-best energy (mean final loss): the unrolled refinement can turn
        # unstable late in a run (measured on bowl_on_mug: better than the start at step 109,
        # worse from ~150 on), so the release keeps the best state seen, not the last
        self.best: dict = {"final_loss": math.inf, "final_chamfer": math.inf, "step": -1, "state": None}
        self._val_final: list[float] = []

    def _refine(self, batch, create_graph: bool):
        with torch.no_grad():
            enc = self.parent_ndf.encode(batch["parent"])
            child_desc = self.child_ndf.descriptors(batch["child_start"], batch["child_start"])
            if not bool(self.energy.fitted):
                self.energy.fit_input_scale(self.parent_ndf.descriptors_from(enc, batch["child_start"]), child_desc)
        with torch.enable_grad():
            _, _, energies, trail, _ = self.refiner.run(enc, batch["child_start"], child_desc,
                                                        create_graph=create_graph)
        return enc, energies, trail

    def _penetration(self, enc, points: torch.Tensor) -> torch.Tensor:
        return penetration(self.parent_ndf, enc, points, self.penetration_margin)

    def training_step(self, batch, batch_idx):
        enc, energies, trail = self._refine(batch, create_graph=True)
        errors = torch.stack([chamfer(p, batch["child_true"]) for p in trail[1:]])   # (steps, B)
        loss = errors.mean()
        logs = {"train/final_chamfer": errors[-1].mean(),
                "train/start_chamfer": chamfer(trail[0].detach(), batch["child_true"]).mean()}
        if self.penetration_weight > 0:
            depth = torch.stack([self._penetration(enc, p) for p in trail[1:]])     # (steps, B)
            loss = loss + self.penetration_weight * depth.mean()
            logs["train/final_penetration"] = depth[-1].mean()
        self.log_dict({"train/loss": loss, **logs}, batch_size=len(errors[0]))
        return loss

    def validation_step(self, batch, batch_idx):
        enc, energies, trail = self._refine(batch, create_graph=False)
        start = chamfer(trail[0], batch["child_true"]).mean()
        final = chamfer(trail[-1].detach(), batch["child_true"]).mean()
        with torch.no_grad():
            depth = [self._penetration(enc, trail[k].detach()).mean() for k in (0, -1)]
        self._val_final.append((float(final), float(final + self.penetration_weight * depth[1])))
        self.log_dict({"val/start_chamfer": start, "val/final_chamfer": final,
                       "val/start_penetration": depth[0], "val/final_penetration": depth[1],
                       "val/energy_drop": (energies[0] - energies[-1]).mean()}, batch_size=len(trail[0]))

    def on_validation_epoch_end(self):
        if self._val_final and not self.trainer.sanity_checking:
            chamfer_value, loss_value = (sum(v) / len(self._val_final) for v in zip(*self._val_final))
            if loss_value < self.best["final_loss"]:
                state = {k: v.detach().clone() for k, v in self.energy.state_dict().items()}
                self.best = {"final_loss": loss_value, "final_chamfer": chamfer_value,
                             "step": int(self.global_step), "state": state}
        self._val_final = []

    def configure_optimizers(self):
        opt = torch.optim.Adam(self.energy.parameters(), lr=self.lr)

        def cosine(step: int) -> float:
            return 0.1 + 0.45 * (1 + math.cos(math.pi * min(step, self.max_steps) / max(1, self.max_steps)))
        return {"optimizer": opt, "lr_scheduler": {"scheduler": torch.optim.lr_scheduler.LambdaLR(opt, cosine),
                                                   "interval": "step"}}


# -- release files ------------------------------------------------------------------------------
def save_ebm(path: str | Path, energy: RelationEnergy, task: str, parent_category: str, child_category: str,
             config: dict, inputs: dict, provenance: dict, metrics: dict) -> None:
    payload = {"format": EBM_FORMAT, "task": task, "parent_category": parent_category,
               "child_category": child_category, "ebm_config": energy.cfg.to_dict(),
               "parent_dim": energy.parent_dim, "child_dim": energy.child_dim,
               "state_dict": {k: v.detach().float().cpu().clone() for k, v in energy.state_dict().items()},
               "config": config, "inputs": inputs, "provenance": provenance, "metrics": metrics}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def load_ebm(path: str | Path, task: str | None = None) -> tuple[RelationEnergy, dict]:
    """(energy in eval mode, the release payload without weights); clear errors for a wrong file."""
    from rndf.models.checkpoint import read_payload

    p = read_payload(path, EBM_FORMAT, "relation energy", "train it (python -m pipelines.train_ebm task=<task>)")
    if task is not None and p["task"] != task:
        raise RndfError(f"relation energy {path} was trained for task '{p['task']}', not '{task}'")
    energy = RelationEnergy(EBMConfig.from_dict(p["ebm_config"]), int(p["parent_dim"]), int(p["child_dim"]))
    try:
        energy.load_state_dict(p["state_dict"])
    except RuntimeError as exc:
        raise RndfError(f"relation energy {path}: weights do not fit its config ({exc})") from None
    meta = {k: v for k, v in p.items() if k != "state_dict"}
    return energy.eval(), meta


def check_energy_fits(meta: dict, parent_ndf: NDF, child_ndf: NDF, path: str = "relation energy") -> None:
    for role, ndf in (("parent", parent_ndf), ("child", child_ndf)):
        if ndf.category != meta[f"{role}_category"]:
            raise RndfError(f"{path} needs a {meta[f'{role}_category']} NDF as {role}, got {ndf.category}")
        if ndf.descriptor_dim != meta[f"{role}_dim"]:
            raise RndfError(f"{path}: the {role} NDF gives {ndf.descriptor_dim}-dimensional descriptors, the "
                            f"energy was trained on {meta[f'{role}_dim']}; retrain it with these checkpoints")
        # another checkpoint of the same size: descriptors the energy never saw
        trained_with = meta.get("inputs", {}).get(meta.get("config", {}).get(f"{role}_checkpoint"))
        loaded = getattr(ndf, "metadata", {}).get("checkpoint_sha256")
        if trained_with and loaded and trained_with != loaded:
            source = meta.get("config", {}).get(f"{role}_checkpoint")
            here = ndf.metadata.get("checkpoint_path", "this checkpoint")
            raise RndfError(f"{path} was trained on {source} as the {role} {ndf.category} NDF (sha256 "
                            f"{trained_with[:12]}), not {here} ({loaded[:12]}): use that file, or train an energy "
                            f"for this one (python -m pipelines.train_ebm task={meta.get('task')} "
                            f"{role}_checkpoint={here} out_path=<a new file>)")


# -- entry point --------------------------------------------------------------------------------
def run_length(cfg: DictConfig) -> tuple[int, float]:
    """(steps, minutes) of a training run: profile.train_ebm's, x the task's steps_scale and minutes_scale."""
    tc = cfg.profile.train_ebm
    steps = max(1, int(round(int(tc.max_steps) * float(cfg.steps_scale))))
    return steps, float(tc.max_minutes) * float(cfg.minutes_scale)


def relation_inputs(cfg: DictConfig):
    """What a trainer of a task's learned relation file reads, set up as every such run starts
    (threads, seeds): (task spec, parent NDF, child NDF, demos, demo paths)."""
    from rndf.demos import read_demos
    from rndf.models import load_ndf
    from rndf.tasks.spec import TaskSpec

    torch.set_num_threads(int(cfg.threads))
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    task = TaskSpec.from_config(to_plain(cfg.task))
    parent = load_ndf(cfg.parent_checkpoint, category=task.parent_ndf)
    child = load_ndf(cfg.child_checkpoint, category=task.child_ndf)
    demo_paths = sorted(Path(cfg.demos_dir).glob("demo_*.mcap"))
    return task, parent, child, read_demos(cfg.demos_dir, task=task.name), demo_paths


def train_ebm(cfg: DictConfig) -> dict:
    """Train the relation energy of `cfg.task`; returns the release metrics."""
    from rndf.data.ebm_samples import EBMSamples
    from rndf.provenance import git_revision

    t0 = time.perf_counter()
    provenance = git_revision()
    task, parent, child, demos, demo_paths = relation_inputs(cfg)
    tc = cfg.profile.train_ebm
    ebm_cfg, aug, motion = (settings_of(k, cfg[k]) for k in ("ebm", "augment", "perturbation"))
    steps, max_minutes = run_length(cfg)
    batch = int(tc.batch_size)
    clouds_from = str(cfg.clouds_from)
    train_set = EBMSamples(demos, aug, steps * batch, int(cfg.seed), "train", clouds_from, motion)
    val_set = EBMSamples(demos, aug, int(tc.val_batches) * batch, int(cfg.seed) + 1, "val", clouds_from, motion)
    module = EBMModule(parent, child, ebm_cfg, float(tc.lr), steps,
                       penetration_weight=float(cfg.loss.penetration_weight),
                       penetration_margin=float(cfg.loss.penetration_margin))
    from rndf.devices import trainer_settings

    trainer = L.Trainer(max_steps=steps, max_time={"minutes": max_minutes},
                        val_check_interval=int(tc.val_every), check_val_every_n_epoch=None,
                        logger=CSVLogger(cfg.run_dir, name="logs"), enable_progress_bar=bool(cfg.progress_bar),
                        callbacks=[LearningRateMonitor(logging_interval="step")],
                        enable_model_summary=False, enable_checkpointing=False,
                        log_every_n_steps=int(tc.log_every), **trainer_settings(cfg.trainer),
                        deterministic=True, num_sanity_val_steps=0, inference_mode=False,
                        gradient_clip_val=float(tc.grad_clip) or None)
    trainer.fit(module, DataLoader(train_set, batch_size=batch, shuffle=False),
                DataLoader(val_set, batch_size=batch))
    last_step, keep_best = int(trainer.global_step), bool(tc.keep_best)
    if keep_best:
        trainer.validate(module, DataLoader(val_set, batch_size=batch), verbose=False)   # the last state too
        if module.best["state"] is not None:
            module.energy.load_state_dict(module.best["state"])
    val = trainer.validate(module, DataLoader(val_set, batch_size=batch), verbose=False)[0]
    metrics = {k: float(v) for k, v in val.items()}
    metrics.update(steps=last_step, train_minutes=(time.perf_counter() - t0) / 60,
                   released_step=int(module.best["step"]) if keep_best else last_step,
                   best_val_final_chamfer=float(module.best["final_chamfer"]),
                   best_val_final_loss=float(module.best["final_loss"]))
    inputs = {p: sha256_file(p) for p in [cfg.parent_checkpoint, cfg.child_checkpoint, *map(str, demo_paths)]}
    if trainer.is_global_zero:     # with N devices every process runs this function; one writes
        save_ebm(cfg.out_path, module.energy, task.name, task.parent, task.child,
                 to_plain(cfg), inputs, provenance, metrics)
        write_json(Path(cfg.out_path).with_suffix(".metrics.json"), metrics)
        from rndf.models.curves import write_curve

        write_curve(Path(cfg.run_dir) / "logs", Path(cfg.out_path).with_suffix(".train.csv"))
    return metrics

"""train(cfg): fit one category's NDF with Lightning, resumable, then export the release file."""

from __future__ import annotations

import json
import logging
import time
import warnings
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.callbacks import LearningRateMonitor, ModelCheckpoint, Timer
from lightning.pytorch.loggers import CSVLogger
from omegaconf import DictConfig
from torch.utils.data import DataLoader

from rndf.config_store import to_plain
from rndf.data.ndf_dataset import NDFShards
from rndf.errors import RndfError
from rndf.io import dumps_json, sha256_file, write_json, write_text
from rndf.models.checkpoint import read_checkpoint, save_ndf, training_totals
from rndf.models.lit import NDFModule
from rndf.models.ndf import NDFConfig
from rndf.models.sampling import EpochShuffle, ResumeEpochShuffle
from rndf.provenance import git_revision


def training_minutes(trainer: L.Trainer) -> float:
    """Minutes spent training so far, across resumed runs (Lightning's Timer state is checkpointed)."""
    for cb in trainer.callbacks:
        if isinstance(cb, Timer):
            return cb.time_elapsed("train") / 60
    return float("nan")


class _ReleaseSnapshots(L.Callback):
    """Every `every` steps write a release-format NDF (loadable by `load_ndf`, evaluable by
    `pipelines.eval_ndf checkpoint=...`): the descriptor-quality-vs-training-time curve."""

    def __init__(self, out_dir: Path, every: int, resolved: dict, manifest_sha: str, provenance: dict,
                 init_sha: dict):
        # plain data, not a closure: ddp_spawn pickles the callbacks into its processes
        self.out_dir, self.every = out_dir, every
        self.resolved, self.manifest_sha, self.provenance, self.init_sha = resolved, manifest_sha, provenance, init_sha

    def save(self, path, ndf, metrics: dict) -> None:
        save_ndf(path, ndf, self.resolved, self.manifest_sha, self.provenance, {**metrics, **self.init_sha})

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        step = trainer.global_step
        if self.every > 0 and step % self.every == 0 and trainer.is_global_zero:
            self.save(self.out_dir / f"ndf_step{step:06d}.ckpt", pl_module.ndf,
                      {"step": step, "train_minutes": training_minutes(trainer)})


# model options a fine-tune may switch on over a checkpoint trained without them: a new head,
# initialised fresh, on the same trunk
# (the weights' prefixes that start fresh); an offset part head also replaces a distance head's layer
GROWABLE_HEADS = {"part_head": ("decoder.part.",), "part_descriptor_weight": (),
                  "part_offset": ("decoder.part.", "decoder.part_basis.")}


def init_weights(ndf, payload: dict, path: str | Path, category: str) -> None:
    """Start from a release checkpoint's weights (`payload`, read from `path`; fine-tuning): the
    same category and the same model config, else a clear error, except that a head of
    `GROWABLE_HEADS` off in the checkpoint may be on here (it starts fresh). The optimiser and
    schedule start afresh."""
    if payload["category"] != category:
        raise RndfError(f"init_from {path} is an NDF for '{payload['category']}', not '{category}'")
    mine = ndf.cfg.to_dict()
    theirs = type(ndf.cfg).from_dict(payload["model_config"]).to_dict()   # options it predates: defaults
    diff = sorted(k for k in mine if theirs[k] != mine[k])
    grown = [k for k in diff if k in GROWABLE_HEADS and not theirs[k]]
    if set(diff) - set(grown):
        raise RndfError(f"init_from {path} has another model config (differs in "
                        f"{', '.join(k for k in diff if k not in grown)}); train with its model group "
                        "or start from scratch (init_from=null)")
    fresh = tuple(prefix for k in grown for prefix in GROWABLE_HEADS[k])
    state = {k: v for k, v in payload["state_dict"].items() if not k.startswith(fresh)}   # () matches none
    missing, unexpected = ndf.load_state_dict(state, strict=not grown)
    if unexpected or any(not m.startswith(fresh) for m in missing):
        raise RndfError(f"init_from {path}: its weights do not fit this model (missing "
                        f"{[m for m in missing if not m.startswith(fresh)]}, unexpected {unexpected})")
    if grown:
        logging.getLogger(__name__).info("init_from %s: new head(s) %s start fresh", path, ", ".join(grown))


# profile.train_ndf settings that do not change the weights a step makes (the schedule's length and
# time cap, logging, snapshots): a run may resume with other values of these
RUNTIME = ("max_steps", "max_minutes", "snapshot_every", "checkpoint_every", "val_every", "val_batches", "log_every")


def trained_with(resolved: dict) -> dict:
    """What of a resolved train_ndf config the weights depend on: the model, the training settings
    but those of RUNTIME, the seed, and the category's canonical symmetry and (with a part head)
    part frames."""
    tc = {k: v for k, v in resolved["profile"]["train_ndf"].items() if k not in RUNTIME}
    out = {"model": NDFConfig.from_dict(resolved["model"]).to_dict(), "train_ndf": tc, "seed": resolved["seed"],
           "symmetry": resolved["category"]["canonical_symmetry"]}
    if float(tc["part_weight"]) > 0:
        out["part_frames"] = list(resolved["category"]["part_frames"])
    return out


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def data_config(data_dir: Path) -> dict:
    """What an NDF data directory was generated from (its manifest less the content hashes): the
    same on every machine that regenerates it with the same config, although the bytes of the
    rendered clouds may differ by float rounding between CPU kinds (docs/data.md, "Determinism")."""
    manifest = json.loads((data_dir / "manifest.json").read_text())
    return {k: manifest[k] for k in ("category", "counts", "seed", "sizes", "randomisation") if k in manifest}


def _stamp_run(run_dir: Path, resolved: dict, data_dir: Path, manifest_sha: str, init_sha: str | None,
               resume: str | None) -> None:
    """Record what the run in `run_dir` trains (`run.json`); resuming a run of another config is an
    error naming the keys that differ. The schedule's length and time cap may change on resume (a
    warm restart to a longer cosine), and the data may be regenerated from the same config (on
    another machine: a run goes on where it was copied to); its hash is recorded, and a change is logged."""
    stamp = run_dir / "run.json"
    mine = {"trained_with": trained_with(resolved), "data": data_config(data_dir), "init_from_sha256": init_sha}
    mine = json.loads(dumps_json(mine))
    if resume and stamp.is_file():
        theirs = json.loads(stamp.read_text())
        seen = theirs.pop("data_manifest_sha256", [])
        if theirs != mine:
            a, b = _flat(theirs), _flat(mine)
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise RndfError(f"run_dir {run_dir} holds a run of another config (differs in {', '.join(keys)}): "
                            "give this run its own run_dir=... or start it afresh with resume=false")
        if manifest_sha not in seen:
            logging.getLogger(__name__).info("train_ndf: %s was regenerated from the same config (other bytes); "
                                             "resuming on it", data_dir)
        mine["data_manifest_sha256"] = [*seen, *([manifest_sha] if manifest_sha not in seen else [])]
    else:
        mine["data_manifest_sha256"] = [manifest_sha]
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text(stamp, dumps_json(mine))


def train(cfg: DictConfig) -> dict:
    """Train (or resume) the NDF of `cfg.category.name`; returns the release metrics."""
    t_start = time.perf_counter()
    provenance = git_revision()   # the code this run starts from
    torch.set_num_threads(int(cfg.threads))
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    tc = cfg.profile.train_ndf
    max_steps, max_minutes = int(tc.max_steps), float(tc.max_minutes)
    logging.getLogger(__name__).info("train_ndf: %s: %d steps, at most %.0f min", cfg.category.name, max_steps,
                                     max_minutes)
    data_dir = Path(cfg.data_dir)
    canonical_weight, frame_weight = float(tc.canonical_weight), float(tc.frame_weight)
    symmetry = str(cfg.category.canonical_symmetry)
    model_cfg = to_plain(cfg.model)
    model = NDFConfig.from_dict(model_cfg)   # the options a model group leaves out at their defaults
    if canonical_weight > 0 and not model.canonical_head:
        raise RndfError("profile.train_ndf.canonical_weight > 0 needs model.canonical_head=true")
    if frame_weight > 0 and not model.frame_head:
        raise RndfError("profile.train_ndf.frame_weight > 0 needs model.frame_head=true")
    part_weight = float(tc.part_weight)
    if part_weight <= 0 and float(model.part_descriptor_weight) > 0:
        raise RndfError("model.part_descriptor_weight > 0 puts the part head into the descriptor: train it "
                        "(profile.train_ndf.part_weight > 0) or set the weight to 0")
    extra = ({"objects_dir": Path(cfg.objects.out_dir) / cfg.category.name, "symmetry": symmetry}
             if canonical_weight > 0 or frame_weight > 0 or part_weight > 0 else {})
    if part_weight > 0:
        part_frames = list(cfg.category.part_frames)
        if int(model.part_head) != len(part_frames):
            raise RndfError(f"profile.train_ndf.part_weight > 0 needs model.part_head = the number of "
                            f"category.part_frames ({len(part_frames)}: {part_frames}), not {model.part_head}")
        extra["part_frames"] = part_frames
    train_set = NDFShards(data_dir, "train", tc.n_points, tc.n_query, seed=int(cfg.seed), **extra)
    val_set = NDFShards(data_dir, "val", tc.n_points, tc.n_query, seed=int(cfg.seed) + 1, **extra)
    # an order per (seed, epoch): a run resumed mid-epoch trains on the batches it would have
    train_loader = DataLoader(train_set, batch_size=tc.batch_size, drop_last=True,
                              sampler=EpochShuffle(len(train_set), int(cfg.seed)))
    val_loader = DataLoader(val_set, batch_size=tc.batch_size)

    optim = {"lr": tc.lr, "max_steps": max_steps, "warmup_steps": tc.warmup_steps,
             "final_lr_fraction": tc.final_lr_fraction}
    module = NDFModule(model_cfg, optim, {"clip": tc.sdf_clip, "sign_weight": tc.sign_weight,
                                     "sign_temperature": tc.sign_temperature,
                                     "consistency_weight": tc.consistency_weight,
                                     "view_weight": float(tc.view_weight), "view_keep": tuple(tc.view_keep),
                                     "canonical_weight": canonical_weight, "frame_weight": frame_weight,
                                     "part_weight": part_weight,
                                     "part_clip": float(tc.part_clip),
                                     "symmetry": symmetry, "seed": int(cfg.seed)}, cfg.category.name)

    run_dir = Path(cfg.run_dir)
    resolved = to_plain(cfg)
    manifest_sha = sha256_file(data_dir / "manifest.json")

    init = cfg.init_from
    # the fine-tuning start is part of every file's lineage (`pipelines.lineage` checks it)
    init_sha, start = {}, None
    if init and Path(init).is_file():
        start = read_checkpoint(init)
        start_steps, start_minutes = training_totals(start)
        init_sha = {"init_from_sha256": sha256_file(init), "init_from_steps": start_steps,
                    "init_from_train_minutes": start_minutes}

    snapshots = _ReleaseSnapshots(run_dir / "snapshots", int(tc.snapshot_every), resolved, manifest_sha, provenance,
                                  init_sha)
    ckpt_cb = ModelCheckpoint(dirpath=run_dir / "checkpoints", save_last=True, save_top_k=0,
                              every_n_train_steps=int(tc.checkpoint_every))
    from rndf.devices import trainer_settings

    trainer = L.Trainer(
        max_steps=max_steps, max_time={"minutes": max_minutes},
        val_check_interval=int(tc.val_every), check_val_every_n_epoch=None,
        limit_val_batches=int(tc.val_batches), logger=CSVLogger(run_dir, name="logs"),
        callbacks=[ckpt_cb, snapshots, ResumeEpochShuffle(train_loader), LearningRateMonitor(logging_interval="step")],
        enable_progress_bar=bool(cfg.progress_bar), enable_model_summary=False,
        log_every_n_steps=int(tc.log_every), **trainer_settings(cfg.trainer), deterministic=True,
        num_sanity_val_steps=0, use_distributed_sampler=False)   # EpochShuffle shares the epoch out
    last = run_dir / "checkpoints" / "last.ckpt"
    resume = str(last) if (cfg.resume and last.is_file()) else None
    _stamp_run(run_dir, resolved, data_dir, manifest_sha, init_sha.get("init_from_sha256"), resume)
    if init and resume is None:
        # a missing start file: read_checkpoint's clear error
        init_weights(module.ndf, start if start is not None else read_checkpoint(init), init, cfg.category.name)
    with warnings.catch_warnings():
        # Lightning's warning that a mid-epoch resume replays the epoch's order: EpochShuffle does not
        warnings.filterwarnings("ignore", message="You're resuming from a checkpoint that ended before")
        trainer.fit(module, train_loader, val_loader, ckpt_path=resume)
    trainer.save_checkpoint(last)

    val = trainer.validate(module, val_loader, verbose=False)[0]
    metrics = {k: float(v) for k, v in val.items()}
    metrics.update(init_sha)
    metrics.update(steps=int(trainer.global_step), train_minutes=training_minutes(trainer),
                   train_minutes_this_run=(time.perf_counter() - t_start) / 60)
    if trainer.is_global_zero:     # with N devices every process runs this function; one writes
        from rndf.models.curves import write_curve

        snapshots.save(cfg.release_path, module.ndf, metrics)
        write_json(Path(cfg.release_path).with_suffix(".metrics.json"), metrics)
        write_curve(run_dir / "logs", Path(cfg.release_path).with_suffix(".train.csv"))
    return metrics

"""A training recipe in phases: each phase continues the one before (a warm restart of the same run
to a new length) or fine-tunes its release file with a fresh optimiser (`init_from`).

The release NDFs are trained so (scratch, warm restarts, fine-tunes, a part head added at the
end; docs/ndf.md, "Release checkpoints"); `release_phases.<category>` in conf/release_phases.yaml
writes each chain down and `pipelines.train_ndf recipe=release` replays it. A phase is a mapping:

    start: scratch | resume | init_from    # the first phase: scratch
    overrides: [profile.train_ndf.max_steps=2400, ...]   # dotlist, on the train_ndf config

Each phase trains in `<run_dir>/phase_<i>` and writes `<run_dir>/phase_<i>/ndf_<category>.ckpt`
(the last phase: `release_path`). A phase whose file has its training settings, the current data
and its start (`phase_done`) is not trained again, so a killed recipe resumes where it stopped
(inside a phase, from its Lightning checkpoint).
"""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from rndf.errors import RndfError
from rndf.io import dumps_json, write_text
from rndf.models.train import OPTIONAL_TRAINING, canonical_symmetry, per_category, planned_steps, steps_scale

STARTS = ("scratch", "resume", "init_from")
# profile.train_ndf settings that do not change the weights (time caps, logging, snapshots)
RUNTIME = ("max_minutes", "snapshot_every", "checkpoint_every", "val_every", "val_batches", "log_every")
# training options added after some release links were trained, at the values those links ran with (the
# configs their checkpoints embed lack them); the options no profile sets are absent at their defaults
LATER_DEFAULTS = {"view_weight": 0.0, "view_keep": [0.5, 0.85], **OPTIONAL_TRAINING}
# overrides a phase may add although the train_ndf config has no such key (options with code defaults)
NEW_KEYS = tuple(f"profile.train_ndf.{k}" for k in OPTIONAL_TRAINING)


def trained_with(cfg: dict, category: str, ignore: tuple[str, ...] = ()) -> dict:
    """What of a resolved train_ndf config (a phase's, or one a checkpoint embeds) the weights
    depend on: the model, the training settings but time caps and logging, the seed and the
    category's step scale, symmetry and (with a part head) part frames; `ignore`: more
    profile.train_ndf keys to leave out."""
    from rndf.models.ndf import NDFConfig

    train_ndf = {**LATER_DEFAULTS, **cfg["profile"]["train_ndf"]}
    tc = {k: v for k, v in train_ndf.items() if k not in RUNTIME and k not in ignore}
    out = {"model": NDFConfig.from_dict(cfg["model"]).to_dict(), "train_ndf": tc, "seed": cfg["seed"],
           "scale": steps_scale(cfg, category), "symmetry": canonical_symmetry(cfg, category)}
    if train_ndf["part_weight"] > 0:
        out["part_frames"] = list(per_category(cfg, "part_frames", category))
    return out


@dataclass(frozen=True)
class PhasePlan:
    index: int
    start: str
    cfg: DictConfig     # the train_ndf config of this phase (no recipe of its own)


def plan_phases(cfg: DictConfig) -> list[PhasePlan]:
    """The phases of `cfg.phases` as train_ndf configs, chained by their run dirs and files."""
    phases = list(cfg.phases or [])
    if not phases:
        raise RndfError(f"no training phases for '{cfg.category.name}' (release_phases.{cfg.category.name} "
                        "is empty): train one phase with recipe=single")
    category, run_root = cfg.category.name, Path(cfg.run_dir)
    plans: list[PhasePlan] = []
    for i, phase in enumerate(phases):
        unknown = set(phase) - {"start", "overrides"}
        # a phase (a list entry, not a config key) may leave out its start and overrides
        start = str(phase.get("start", "scratch" if i == 0 else "init_from"))
        if unknown or start not in STARTS or (start == "scratch") != (i == 0):
            raise RndfError(f"release_phases.{category}[{i}]: a phase is {{start, overrides}} with start "
                            f"scratch for the first phase and resume or init_from after it, not {dict(phase)}")
        c = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
        with open_dict(c):
            c.phases, c.recipe = [], "single"
            overrides = [str(o) for o in phase.get("overrides", [])]
            try:
                dotlist = OmegaConf.from_dotlist(overrides)
            except Exception as exc:   # a malformed dotlist entry: name the phase
                raise RndfError(f"release_phases.{category}[{i}].overrides: {exc}") from None
            for o in overrides:
                key = o.split("=", 1)[0].lstrip("+")
                if not _known(c, key):   # a misspelt key would be added and never read
                    raise RndfError(f"release_phases.{category}[{i}]: no setting '{key}' in the train_ndf config")
            c.merge_with(dotlist)
            c.profile.train_ndf.max_minutes = float(cfg.phase_max_minutes)
            c.run_dir = str(run_root / f"phase_{i}")
            last = i == len(phases) - 1
            c.release_path = str(cfg.release_path) if last else str(run_root / f"phase_{i}" / f"ndf_{category}.ckpt")
            c.init_from = plans[-1].cfg.release_path if start == "init_from" else None
            c.resume = True
        plans.append(PhasePlan(i, start, c))
    return plans


def _known(cfg: DictConfig, key: str) -> bool:
    from dataclasses import fields

    from rndf.models.ndf import NDFConfig

    if OmegaConf.select(cfg, key, default="__missing__") != "__missing__" or key in NEW_KEYS:
        return True
    return key.startswith("model.") and key[len("model."):] in {f.name for f in fields(NDFConfig)}


def _identity(plan: PhasePlan) -> dict:
    """What a phase's file must have been trained with for the phase to count as done."""
    mine = OmegaConf.to_container(plan.cfg, resolve=True)
    return {"phase": plan.index, "start": plan.start, **trained_with(mine, plan.cfg.category.name)}


def phase_done(plan: PhasePlan, prev: PhasePlan | None = None) -> bool:
    """Its file exists, was trained with this phase's settings on the current data, from the
    previous phase's file (init_from), and reached the phase's last step."""
    from rndf.io import sha256_file
    from rndf.models.checkpoint import read_checkpoint

    path = Path(plan.cfg.release_path)
    if not path.is_file():
        return False
    try:
        payload = read_checkpoint(path)
    except RndfError:
        return False
    category = plan.cfg.category.name
    mine = OmegaConf.to_container(plan.cfg, resolve=True)
    manifest = Path(plan.cfg.data_dir) / "manifest.json"
    if trained_with(payload["config"], category) != trained_with(mine, category) or \
            payload["metrics"].get("steps") != planned_steps(mine, category):
        return False
    if manifest.is_file() and payload.get("data_manifest_sha256") != sha256_file(manifest):
        return False
    if plan.start == "init_from":
        start = Path(prev.cfg.release_path)
        return start.is_file() and payload["metrics"].get("init_from_sha256") == sha256_file(start)
    return True


def _prepare_run_dir(plan: PhasePlan, prev: PhasePlan | None, continue_killed: bool) -> None:
    """A phase's run dir: kept when it holds a killed run of this very phase (`continue_killed`),
    else emptied; a warm restart starts from the previous phase's Lightning state."""
    run_dir = Path(plan.cfg.run_dir)
    stamp = run_dir / "phase.json"
    same = stamp.is_file() and stamp.read_text() == dumps_json(_identity(plan))
    if not (continue_killed and same):
        shutil.rmtree(run_dir, ignore_errors=True)
        run_dir.mkdir(parents=True)
        if plan.start == "resume":
            theirs = Path(prev.cfg.run_dir) / "checkpoints" / "last.ckpt"
            if not theirs.is_file():
                raise RndfError(f"phase {plan.index} resumes phase {prev.index}, whose Lightning checkpoint "
                                f"{theirs} is missing: delete {prev.cfg.release_path} to train that phase again")
            (run_dir / "checkpoints").mkdir()
            shutil.copyfile(theirs, run_dir / "checkpoints" / "last.ckpt")
        write_text(stamp, dumps_json(_identity(plan)))


def train_phases(cfg: DictConfig) -> dict:
    """Train the recipe's phases in order; the last phase's metrics. Finished phases are skipped;
    once a phase trains (changed, or never finished), every phase after it trains afresh."""
    from rndf.models.checkpoint import read_checkpoint
    from rndf.models.train import train

    log = logging.getLogger(__name__)
    plans, metrics, training = plan_phases(cfg), {}, False
    for plan in plans:
        prev = plans[plan.index - 1] if plan.index else None
        if not training and phase_done(plan, prev):
            log.info("train_ndf: phase %d done (%s)", plan.index, plan.cfg.release_path)
            continue
        _prepare_run_dir(plan, prev, continue_killed=not training)
        training = True
        log.info("train_ndf: phase %d (%s) -> %s", plan.index, plan.start, plan.cfg.release_path)
        metrics = train(plan.cfg)
        want = planned_steps(OmegaConf.to_container(plan.cfg, resolve=True), plan.cfg.category.name)
        if metrics["steps"] != want:
            raise RndfError(f"phase {plan.index} of {plan.cfg.category.name} stopped at step {metrics['steps']}, "
                            f"not {want} (its time cap, phase_max_minutes={cfg.phase_max_minutes}): raise it and "
                            "run again; the phase continues from its Lightning checkpoint")
    return metrics or dict(read_checkpoint(plans[-1].cfg.release_path)["metrics"])

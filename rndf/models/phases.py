"""A training recipe in phases: each phase continues the one before (a warm restart of the same run
to a new length) or fine-tunes its release file with a fresh optimiser (`init_from`).

The release NDFs were trained so, across sessions (scratch, warm restarts, fine-tunes, a part head
added at the end); `release_phases.<category>` in conf/config.yaml writes each chain down and
`pipelines.train_ndf recipe=release` replays it. A phase is a mapping:

    start: scratch | resume | init_from    # the first phase: scratch
    overrides: [profile.train_ndf.max_steps=2400, ...]   # dotlist, on the train_ndf config

Each phase trains in `<run_dir>/phase_<i>` and writes `<run_dir>/phase_<i>/ndf_<category>.ckpt`
(the last phase: `release_path`). A phase whose file exists with the config this recipe gives it is
not trained again, so a killed recipe resumes where it stopped (inside a phase, from its Lightning
checkpoint).
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from rndf.errors import RndfError
from rndf.io import write_json

STARTS = ("scratch", "resume", "init_from")
RUNTIME_KEYS = ("threads",)   # config keys that do not change what a phase trains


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
        start = str(phase.get("start", "scratch" if i == 0 else "init_from"))
        if unknown or start not in STARTS or (start == "scratch") != (i == 0):
            raise RndfError(f"release_phases.{category}[{i}]: a phase is {{start, overrides}} with start "
                            f"scratch for the first phase and resume or init_from after it, not {dict(phase)}")
        c = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
        with open_dict(c):
            c.phases, c.recipe = [], "single"
            try:
                c.merge_with(OmegaConf.from_dotlist([str(o) for o in phase.get("overrides", [])]))
            except Exception as exc:   # a malformed dotlist entry: name the phase
                raise RndfError(f"release_phases.{category}[{i}].overrides: {exc}") from None
            c.profile.train_ndf.max_minutes = float(cfg.phase_max_minutes)
            c.run_dir = str(run_root / f"phase_{i}")
            last = i == len(phases) - 1
            c.release_path = str(cfg.release_path) if last else str(run_root / f"phase_{i}" / f"ndf_{category}.ckpt")
            c.init_from = plans[-1].cfg.release_path if start == "init_from" else None
            c.resume = True
        plans.append(PhasePlan(i, start, c))
    return plans


def _trained_config(plan: PhasePlan) -> dict:
    mine = OmegaConf.to_container(plan.cfg, resolve=True)
    return {k: v for k, v in mine.items() if k not in RUNTIME_KEYS}


def phase_done(plan: PhasePlan) -> bool:
    """Its file exists and was trained with exactly this phase's config."""
    from rndf.models.checkpoint import read_checkpoint

    path = Path(plan.cfg.release_path)
    if not path.is_file():
        return False
    try:
        embedded = read_checkpoint(path)["config"]
    except RndfError:
        return False
    return {k: v for k, v in embedded.items() if k not in RUNTIME_KEYS} == _trained_config(plan)


def _prepare_run_dir(plan: PhasePlan, prev: PhasePlan | None, continue_killed: bool) -> None:
    """A phase's run dir: kept when it holds a killed run of this very phase (`continue_killed`),
    else emptied; a warm restart starts from the previous phase's Lightning state."""
    run_dir = Path(plan.cfg.run_dir)
    stamp = run_dir / "phase.json"
    same = stamp.is_file() and json.loads(stamp.read_text()) == _trained_config(plan)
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
        write_json(stamp, _trained_config(plan))


def train_phases(cfg: DictConfig) -> dict:
    """Train the recipe's phases in order; the last phase's metrics. Finished phases are skipped;
    once a phase trains (changed, or never finished), every phase after it trains afresh."""
    from rndf.models.checkpoint import read_checkpoint
    from rndf.models.train import train

    log = logging.getLogger(__name__)
    plans, metrics, training = plan_phases(cfg), {}, False
    for plan in plans:
        if not training and phase_done(plan):
            log.info("train_ndf: phase %d done (%s)", plan.index, plan.cfg.release_path)
            continue
        _prepare_run_dir(plan, plans[plan.index - 1] if plan.index else None, continue_killed=not training)
        training = True
        log.info("train_ndf: phase %d (%s) -> %s", plan.index, plan.start, plan.cfg.release_path)
        metrics = train(plan.cfg)
    return metrics or dict(read_checkpoint(plans[-1].cfg.release_path)["metrics"])

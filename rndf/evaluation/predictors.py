"""The one interface every evaluated method implements: an observation in, a prediction out.

    predictor = build_predictor(cfg, task)          # conf/method/<name>.yaml chose eval.method
    pred = predictor.predict(Observation(parent_points, child_points, seed, trial, views))
    pred.T_B, pred.info                             # the child's motion; what each step did

A predictor sees the segmented clouds, the depth views they came from and a seed. Only a predictor
that declares `uses_truth` (the oracle, which checks the harness) is given the trial's true set-up;
`records` says whether it records its optimisation when given a recorder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Protocol

import numpy as np
from omegaconf import DictConfig, OmegaConf

from rndf.errors import RndfError
from rndf.tasks.registry import Registry

QUERY_KEYS = ("parent_query_origin", "child_query_origin", "parent_query_pose", "child_query_pose")


@dataclass(frozen=True)
class Observation:
    parent_points: np.ndarray          # (N, 3) segmented parent cloud, world frame
    child_points: np.ndarray           # (M, 3) child cloud
    seed: int                          # the trial's inference seed
    trial: int                         # the trial's index
    views: object = None               # rndf.sim.DepthViews the clouds were taken from
    truth: object = None               # the TrialSetup, only for a predictor that `uses_truth`
    # whether an earlier run's record of a trial (pair, poses) is this trial: lets a predictor
    # reuse recorded localisations without being shown the true set-up
    matches_record: Callable[[dict], bool] | None = None


@dataclass
class Prediction:
    T_B: np.ndarray                    # 4x4 world motion of the child
    info: dict = field(default_factory=dict)   # per-step records (kept in the trial's record)


class Predictor(Protocol):
    uses_truth: bool
    records: bool

    def predict(self, obs: Observation, recorder=None) -> Prediction: ...


class OraclePredictor:
    """T_B from the true poses and semantic frames: the bound that checks the harness."""
    uses_truth, records = True, False

    def __init__(self, task, scene_cfg):
        from rndf.sim import Scene

        self.task, self.scene = task, Scene(scene_cfg, table=False)

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        from rndf.tasks.oracle import oracle_relation

        setup = obs.truth
        rel = oracle_relation(self.scene, setup.parent, setup.child, self.task.relation,
                              np.random.default_rng(obs.seed))
        return Prediction(setup.parent_pose @ rel @ np.linalg.inv(setup.child_pose), {})


class CallablePredictor:
    """A function `fn(obs) -> (T_B, info)` as a predictor (tests, quick experiments)."""

    def __init__(self, fn: Callable[[Observation], tuple], uses_truth: bool = False, records: bool = False,
                 with_recorder: bool = False):
        self.fn, self.uses_truth, self.records, self.with_recorder = fn, uses_truth, records, with_recorder

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        T_B, info = self.fn(obs, recorder) if self.with_recorder else self.fn(obs)
        return Prediction(np.asarray(T_B, float), dict(info))


class PatchMatchPredictor:
    """The baseline: a demo's placement carried over by registering its clouds onto the observed ones."""
    uses_truth, records = False, False

    def __init__(self, demos, voxel: float, ransac_iters: int, ransac: str):
        from rndf.baselines.patch_match import demo_clouds

        self.demos, self.voxel, self.ransac_iters, self.ransac = demos, voxel, ransac_iters, ransac
        self.prepared = demo_clouds(demos, voxel)     # once: every trial registers onto the same demos

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        from rndf.baselines.patch_match import patch_match_relation

        T_B, info = patch_match_relation(self.demos, obs.parent_points, obs.child_points, self.voxel, obs.seed,
                                         self.ransac_iters, self.ransac, self.prepared)
        return Prediction(T_B, info)


class RNDFPredictor:
    """R-NDF (with a refiner: R-NDF + EBM) through `Relation.run`, the chain a user's
    `Relation.infer_relation` runs; with `recorded` localisations (`eval.predictions_from`) the
    localisations are an earlier run's. The clearance step is the evaluation's final placement."""
    uses_truth = False

    def __init__(self, relation, recorded: dict | None = None, recorded_from: str | None = None):
        self.relation, self.recorded, self.recorded_from = relation, recorded, recorded_from
        self.records = recorded is None

    def _localised(self, obs: Observation):
        if obs.trial not in self.recorded:
            raise RndfError(f"eval.predictions_from={self.recorded_from} has no prediction for trial {obs.trial}")
        T_B, info, record = self.recorded[obs.trial]
        if obs.matches_record is None or not obs.matches_record(record):
            raise RndfError(f"eval.predictions_from={self.recorded_from}: trial {obs.trial} was another pair or "
                            "pose (a run of another seed, split or object set)")
        frames = {r: info[f"{r}_query_pose"] for r in ("parent", "child") if f"{r}_query_pose" in info}
        return T_B, frames, info

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        rel = self.relation
        if self.recorded is None:
            run = rel.run(obs.parent_points, obs.child_points, obs.seed, recorder=recorder)
            loc = run.localisation
            info = {"parent_loss": loc.parent_frame.loss, "child_loss": loc.child_frame.loss,
                    "parent_localise_seconds": loc.parent_frame.seconds,
                    "child_localise_seconds": loc.child_frame.seconds}
            info.update(_frame_info(run.frames))
        else:
            T_B, frames, recorded_info = self._localised(obs)
            if rel.patches is not None and len(frames) < 2:
                raise RndfError("eval.local_registration needs the localised query poses; the run in "
                                "eval.predictions_from predates them: evaluate without predictions_from")
            run = rel.run(obs.parent_points, obs.child_points, obs.seed, localised=(T_B, frames))
            info = dict(recorded_info, localisations_from=self.recorded_from)
        if run.registration is not None:
            roles = rel.registration.roles
            info.update(T_B_before_registration=run.T_B_localised.tolist(),
                        registration={**run.registration, "seconds": run.registration_seconds})
            for role in roles:
                for k in (f"{role}_query_pose", f"{role}_query_origin"):
                    info[f"{k}_before_registration"] = info[k]
                info.update(_frame_info({role: run.registered_frames[role]}))
        if run.refinement is not None:
            ref = run.refinement
            info.update(T_B_before_refinement=run.T_B_unrefined.tolist(), energies=ref.energies,
                        refine_shift_m=ref.shift_m, refine_rotation_deg=ref.rotation_deg,
                        refine_seconds=run.refine_seconds)
        return Prediction(run.T_B, info)


def _frame_info(frames: dict) -> dict:
    out = {}
    for role, pose in frames.items():
        pose = np.asarray(pose, float)
        out[f"{role}_query_origin"] = pose[:3, 3].tolist()
        out[f"{role}_query_pose"] = pose.tolist()
    return out


def recorded_localisations(cfg: DictConfig, task) -> dict:
    """`eval.predictions_from`: each trial's R-NDF relative pose (and localisation info) from an
    earlier run of rndf or rndf_ebm on the same setting, index -> (T_B, info, record). The run's
    task, pose mode, seed and split must be this one's; each record's pair and poses are checked
    against the trial when it is used."""
    from rndf.evaluation.trial_log import parse_records

    run = Path(cfg.eval.predictions_from)
    metrics_path, trials_path = run / "metrics.json", run / "trials.jsonl"
    if not metrics_path.is_file() or not trials_path.is_file():
        raise RndfError(f"eval.predictions_from={run}: no metrics.json and trials.jsonl there (a finished "
                        "evaluation run's directory)")
    m = json.loads(metrics_path.read_text())
    want = {"task": task.name, "pose": cfg.eval.pose}
    got = {"task": m.get("task"), "pose": m.get("pose")}
    if got != want or m.get("method") not in ("rndf", "rndf_ebm"):
        raise RndfError(f"eval.predictions_from={run}: a {m.get('method')} run of {got['task']} / {got['pose']}; "
                        f"reusing localisations needs an rndf or rndf_ebm run of {want['task']} / {want['pose']}")
    if "seed" in m and (m["seed"], m.get("split")) != (cfg.eval.seed, cfg.eval.split):
        raise RndfError(f"eval.predictions_from={run}: run with seed {m['seed']} on the {m.get('split')} split, "
                        f"this evaluation has seed {cfg.eval.seed} on {cfg.eval.split}")
    out = {}
    for r in parse_records(trials_path.read_text().splitlines()):
        if "T_B" not in r:
            continue
        i = r.get("info", {})
        info = {k: i[k] for k in ("parent_loss", "child_loss", *QUERY_KEYS) if k in i}
        # a registered run keeps the localised frames as they were found
        info.update({k: i[f"{k}_before_registration"] for k in QUERY_KEYS if f"{k}_before_registration" in i})
        # a placed run keeps the unplaced poses; an rndf_ebm run's R-NDF pose is its unrefined one
        T_B = i.get("T_B_before_registration", i.get("T_B_before_refinement_before_placement", i.get(
            "T_B_before_refinement", i.get("T_B_before_placement", r["T_B"]))))
        out[int(r["trial"])] = (np.asarray(T_B, float), info, r)
    return out


def _relation(cfg: DictConfig, task):
    """The `Relation` the config describes: NDFs on eval.device, targets, eval.localize, the demos'
    patches when eval.local_registration is on, the energy refiner for rndf_ebm."""
    from rndf.devices import resolve_device
    from rndf.inference.local_registration import DemoPatches, LocalRegistrationSettings
    from rndf.inference.relation import LocalizeSettings, Relation, RelationTargets
    from rndf.models import load_ndf

    device = resolve_device(cfg.eval.device, "eval.device")     # where the localisation runs
    parent_ndf = load_ndf(cfg.eval.parent_checkpoint, category=task.parent, device=device)
    child_ndf = load_ndf(cfg.eval.child_checkpoint, category=task.child, device=device)
    targets = RelationTargets.load(cfg.eval.targets, task=task.name)
    targets.check_models(parent_ndf, child_ndf)
    settings = LocalizeSettings(**OmegaConf.to_container(cfg.eval.localize))
    reg = OmegaConf.to_container(cfg.eval.local_registration, resolve=True)
    patches = registration = None
    if reg.pop("enabled"):
        patches = DemoPatches.load(reg.pop("patches"), task=task.name)
        registration = LocalRegistrationSettings(**reg)
    refiner = None
    if cfg.eval.method == "rndf_ebm":
        from rndf.inference.refine import EnergyRefiner, RefineSettings

        # the energy descent runs on the CPU, with its own copies of the NDFs
        on_cpu = ((parent_ndf, child_ndf) if device.type == "cpu" else
                  (load_ndf(cfg.eval.parent_checkpoint, category=task.parent),
                   load_ndf(cfg.eval.child_checkpoint, category=task.child)))
        refiner = EnergyRefiner(cfg.eval.ebm, task.name, *on_cpu,
                                RefineSettings(**OmegaConf.to_container(cfg.eval.refine, resolve=True)))
    return Relation(parent_ndf, child_ndf, targets, settings, patches=patches, registration=registration,
                    refiner=refiner)


# eval.method -> the builder of its predictor from the evaluate config and the task; a new method
# registers here (and gets a conf/method/<name>.yaml preset): docs/extending.md, "A new method"
PREDICTORS: Registry[Callable[[DictConfig, object], Predictor]] = Registry("eval.method")
REUSES_LOCALISATIONS = ("rndf", "rndf_ebm")     # the methods eval.predictions_from can feed


@PREDICTORS.register("rndf")
@PREDICTORS.register("rndf_ebm")
def _rndf(cfg: DictConfig, task) -> Predictor:
    recorded = recorded_localisations(cfg, task) if cfg.eval.predictions_from else None
    return RNDFPredictor(_relation(cfg, task), recorded, cfg.eval.predictions_from)


@PREDICTORS.register("patch_match")
def _patch_match(cfg: DictConfig, task) -> Predictor:
    from rndf.demos import read_demos

    pm = cfg.eval.patch_match
    return PatchMatchPredictor(read_demos(cfg.eval.demos_dir, task=task.name), pm.voxel, pm.ransac_iters, pm.ransac)


@PREDICTORS.register("oracle")
def _oracle(cfg: DictConfig, task) -> Predictor:
    return OraclePredictor(task, OmegaConf.to_container(cfg.scene, resolve=True))


def build_predictor(cfg: DictConfig, task) -> Predictor:
    """The predictor of `cfg.eval.method` (conf/method/<name>.yaml) for `task`."""
    method = cfg.eval.method
    builder = PREDICTORS[method]
    if cfg.eval.predictions_from and method not in REUSES_LOCALISATIONS:
        raise RndfError(f"eval.predictions_from reuses R-NDF localisations: it needs eval.method "
                        f"{' or '.join(REUSES_LOCALISATIONS)}, not {method}")
    return builder(cfg, task)

"""The one interface every evaluated method implements: an observation in, a prediction out.

    predictor = build_predictor(cfg, task)          # conf/method/<name>.yaml chose eval.method
    pred = predictor.predict(Observation(parent_points, child_points, seed, trial, views))
    pred.T_B, pred.poses, pred.steps                # the child's motion; T_B and measures per step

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
from omegaconf import DictConfig

from rndf.config_store import settings_of, to_plain
from rndf.errors import RndfError
from rndf.evaluation.records import QueryFrames, StagePoses, StepRecords, TrialRecord
from rndf.tasks.registry import Registry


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
    support_z: float | None = None     # the table top's height: where objects rest


@dataclass
class Prediction:
    T_B: np.ndarray                    # 4x4 world motion of the child
    poses: StagePoses = field(default_factory=StagePoses)     # T_B after each step that ran
    frames: QueryFrames = field(default_factory=QueryFrames)  # the localised query frames
    steps: StepRecords = field(default_factory=StepRecords)   # what each step measured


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
        T_B = setup.parent_pose @ rel @ np.linalg.inv(setup.child_pose)
        return Prediction(T_B, StagePoses(predicted=T_B.tolist()))


class CallablePredictor:
    """A function `fn(obs)` (with_recorder: `fn(obs, recorder)`) as a predictor (tests, quick
    experiments): it returns a `Prediction`, or `(T_B, measures)` (kept as `steps.method`)."""

    def __init__(self, fn: Callable[[Observation], tuple], uses_truth: bool = False, records: bool = False,
                 with_recorder: bool = False):
        self.fn, self.uses_truth, self.records, self.with_recorder = fn, uses_truth, records, with_recorder

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        out = self.fn(obs, recorder) if self.with_recorder else self.fn(obs)
        if isinstance(out, Prediction):
            return out
        T_B, measures = out
        T_B = np.asarray(T_B, float)
        return Prediction(T_B, StagePoses(predicted=T_B.tolist()), steps=StepRecords(method=dict(measures)))


class PatchMatchPredictor:
    """The baseline: a demo's placement carried over by registering its clouds onto the observed ones."""
    uses_truth, records = False, False

    def __init__(self, demos, settings):
        from rndf.baselines.patch_match import demo_clouds

        self.demos, self.settings = demos, settings    # a PatchMatchSettings
        self.prepared = demo_clouds(demos, settings.voxel)     # once: every trial registers onto the same demos

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        from rndf.baselines.patch_match import patch_match_relation

        T_B, info = patch_match_relation(self.demos, obs.parent_points, obs.child_points, self.settings, obs.seed,
                                         self.prepared)
        return Prediction(T_B, StagePoses(predicted=np.asarray(T_B).tolist()), steps=StepRecords(method=dict(info)))


class RNDFPredictor:
    """R-NDF (with a refiner: R-NDF + EBM) through `Relation.run`, the chain a user's
    `Relation.infer_relation` runs; with `recorded` localisations (`eval.predictions_from`) the
    localisations are an earlier run's. The clearance step is the evaluation's final placement."""
    uses_truth = False

    def __init__(self, relation, recorded: dict | None = None, recorded_from: str | None = None):
        self.relation, self.recorded, self.recorded_from = relation, recorded, recorded_from
        self.records = recorded is None

    def _localised(self, obs: Observation) -> TrialRecord:
        if obs.trial not in self.recorded:
            raise RndfError(f"eval.predictions_from={self.recorded_from} has no prediction for trial {obs.trial}")
        record = self.recorded[obs.trial]
        if obs.matches_record is None or not obs.matches_record(record):
            raise RndfError(f"eval.predictions_from={self.recorded_from}: trial {obs.trial} was another pair or "
                            "pose (a run of another seed, split or object set)")
        return record

    def predict(self, obs: Observation, recorder=None) -> Prediction:
        rel = self.relation
        if self.recorded is None:
            run = rel.run(obs.parent_points, obs.child_points, obs.seed, recorder=recorder, support_z=obs.support_z)
            loc = run.localisation
            localisation = {"parent_loss": loc.parent_frame.loss, "child_loss": loc.child_frame.loss,
                            "parent_seconds": loc.parent_frame.seconds, "child_seconds": loc.child_frame.seconds}
            for role, res in (("parent", loc.parent_frame), ("child", loc.child_frame)):
                if len(res.init_losses) > 1:   # every hypothesis: its final loss and its up against the demos'
                    up = (res.init_poses[:, :3, :3] @ rel.targets.query_up())[:, 2]
                    localisation[f"{role}_hypotheses"] = {"losses": np.asarray(res.init_losses).tolist(),
                                                          "up_cos": up.tolist(), "chosen": int(res.best_init)}
            localised_frames = {role: np.asarray(pose, float).tolist() for role, pose in run.frames.items()}
            if len(run.candidates) > 1:     # several placements: each candidate's localised T_B and score
                localisation["candidates"] = [{"T_B": np.asarray(c["T_B"], float).tolist(), "score": c["score"]}
                                              for c in run.candidates]
        else:
            record = self._localised(obs)
            localised_frames = dict(record.frames.localised)
            if rel.patches is not None and len(localised_frames) < 2:
                raise RndfError("eval.local_registration needs the localised query poses; the run in "
                                "eval.predictions_from predates them: evaluate without predictions_from")
            frames = {role: np.asarray(pose, float) for role, pose in localised_frames.items()}
            run = rel.run(obs.parent_points, obs.child_points, obs.seed,
                          localised=(np.asarray(record.poses.localised, float), frames))
            localisation = {k: v for k, v in (record.steps.localisation or {}).items() if k != "from"}
            localisation["from"] = self.recorded_from
        poses = StagePoses(localised=np.asarray(run.T_B_localised).tolist(), predicted=np.asarray(run.T_B).tolist())
        out = Prediction(run.T_B, poses, QueryFrames(localised=localised_frames),
                         StepRecords(localisation=localisation))
        if run.registration is not None:
            poses.registered = np.asarray(run.T_B_unrefined).tolist()
            out.frames.registered = {role: np.asarray(run.registered_frames[role], float).tolist()
                                     for role in rel.registration.roles}
            out.steps.registration = {**run.registration, "seconds": run.registration_seconds}
        if run.refinement is not None:
            ref = run.refinement
            poses.refined = np.asarray(run.T_B_refined).tolist()
            out.steps.refinement = {"energies": ref.energies, "shift_m": ref.shift_m,
                                    "rotation_deg": ref.rotation_deg, "seconds": run.refine_seconds}
        return out


def recorded_localisations(cfg: DictConfig, task) -> dict:
    """`eval.predictions_from`: each trial's record from an earlier run of rndf or rndf_ebm on the
    same setting (its `poses.localised`, `frames.localised` and localisation losses are reused),
    index -> record. The run's
    task, pose mode, seed and split must be this one's; each record's pair and poses are checked
    against the trial when it is used."""
    from rndf.evaluation.trial_log import read_records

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
    for r in read_records(trials_path):
        if r.poses.localised is not None:
            out[r.trial] = r
    return out


def relation_from_config(cfg: DictConfig, task):
    """The `Relation` the config describes: NDFs on eval.device, targets, eval.localize, the demos'
    patches when eval.local_registration is on, the energy refiner for rndf_ebm."""
    from rndf.devices import resolve_device
    from rndf.inference.local_registration import DemoPatches
    from rndf.inference.relation import Relation, RelationTargets
    from rndf.models import load_ndf

    device = resolve_device(cfg.eval.device, "eval.device")     # where the localisation runs
    parent_ndf = load_ndf(cfg.eval.parent_checkpoint, category=task.parent_ndf, device=device)
    child_ndf = load_ndf(cfg.eval.child_checkpoint, category=task.child_ndf, device=device)
    targets = RelationTargets.load(cfg.eval.targets, task=task.name)
    targets.check_models(parent_ndf, child_ndf)
    settings = settings_of("localize", cfg.eval.localize)
    step = settings_of("local_registration", cfg.eval.local_registration)
    patches = registration = None
    if step.enabled:
        patches = DemoPatches.load(step.patches, task=task.name)
        registration = step.settings()
    refiner = None
    if cfg.eval.method == "rndf_ebm":
        from rndf.inference.refine import EnergyRefiner

        # the energy descent runs on the CPU, with its own copies of the NDFs
        on_cpu = ((parent_ndf, child_ndf) if device.type == "cpu" else
                  (load_ndf(cfg.eval.parent_checkpoint, category=task.parent_ndf),
                   load_ndf(cfg.eval.child_checkpoint, category=task.child_ndf)))
        refiner = EnergyRefiner(cfg.eval.ebm, task.name, *on_cpu, settings_of("refine", cfg.eval.refine))
    return Relation(parent_ndf, child_ndf, targets, settings, patches=patches, registration=registration,
                    refiner=refiner, candidates=settings_of("candidates", cfg.eval.candidates))


# eval.method -> the builder of its predictor from the evaluate config and the task; a new method
# registers here (and gets a conf/method/<name>.yaml preset): docs/extending.md, "A new method"
PREDICTORS: Registry[Callable[[DictConfig, object], Predictor]] = Registry("eval.method")
REUSES_LOCALISATIONS = ("rndf", "rndf_ebm")     # the methods eval.predictions_from can feed


@PREDICTORS.register("rndf")
@PREDICTORS.register("rndf_ebm")
def _rndf(cfg: DictConfig, task) -> Predictor:
    recorded = recorded_localisations(cfg, task) if cfg.eval.predictions_from else None
    return RNDFPredictor(relation_from_config(cfg, task), recorded, cfg.eval.predictions_from)


@PREDICTORS.register("patch_match")
def _patch_match(cfg: DictConfig, task) -> Predictor:
    from rndf.demos import read_demos

    return PatchMatchPredictor(read_demos(cfg.eval.demos_dir, task=task.name), settings_of("patch_match", cfg.eval.patch_match))


@PREDICTORS.register("pose_regression")
def _pose_regression(cfg: DictConfig, task) -> Predictor:
    from rndf.baselines.pose_regression import PoseRegressionPredictor, check_encoders_fit, load_pose_regressor
    from rndf.devices import resolve_device
    from rndf.models import load_ndf

    path = cfg.eval.pose_regression
    model, meta = load_pose_regressor(path, task=task.name)
    parent = load_ndf(cfg.eval.parent_checkpoint, category=task.parent_ndf)
    child = load_ndf(cfg.eval.child_checkpoint, category=task.child_ndf)
    check_encoders_fit(meta, parent, child, path)
    return PoseRegressionPredictor(model, parent, child, resolve_device(cfg.eval.device, "eval.device"))


@PREDICTORS.register("oracle")
def _oracle(cfg: DictConfig, task) -> Predictor:
    return OraclePredictor(task, to_plain(cfg.scene))


def build_predictor(cfg: DictConfig, task) -> Predictor:
    """The predictor of `cfg.eval.method` (conf/method/<name>.yaml) for `task`."""
    method = cfg.eval.method
    builder = PREDICTORS[method]
    if cfg.eval.predictions_from and method not in REUSES_LOCALISATIONS:
        raise RndfError(f"eval.predictions_from reuses R-NDF localisations: it needs eval.method "
                        f"{' or '.join(REUSES_LOCALISATIONS)}, not {method}")
    return builder(cfg, task)

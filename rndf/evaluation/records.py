"""A trial's record: what was set up, what each step of the method produced, how it was judged.

    record = run_trial(...)                      # rndf.evaluation.relational
    record.judged.success, record.poses.localised, record.frames.final("child")
    line = json.dumps(record.to_json(), sort_keys=True)     # one line of trials.jsonl
    record = TrialRecord.from_json(json.loads(line))       # version 2 records are read too

Poses are 4x4 nested lists (world frame). `T_B` is the child's world motion: a trial moves the
child from `child_pose` by T_B and judges it with the parent at `parent_judged_pose`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Mapping

import numpy as np

from rndf.errors import RndfError

# 3: typed blocks (`poses`, `frames`, `steps`, `judged`); 2: the same facts as flat keys and
# `info["T_B_before_*"]` (read by `TrialRecord.from_json`); 1 (no settled pose) is not read
RECORD_VERSION = 3
Pose = list


@dataclass
class StagePoses:
    """T_B after each step of the method's chain (localise -> register -> refine -> clearance);
    None where the step did not run."""
    localised: Pose | None = None       # from the two localisations (R-NDF's relative pose)
    registered: Pose | None = None      # after the local registration onto the demos' patches
    refined: Pose | None = None         # after the energy refinement (R-NDF + EBM)
    predicted: Pose | None = None       # the method's output (the last of the above, or a baseline's)
    placed: Pose | None = None          # after the evaluation's clearance step
    unrefined_placed: Pose | None = None   # a refining method's unrefined pose after the clearance step

    @property
    def unrefined(self) -> Pose | None:
        """The pose the refinement started from; None for a method that does not refine."""
        if self.refined is None:
            return None
        return self.registered if self.registered is not None else self.localised

    @property
    def judged_unrefined(self) -> Pose | None:
        """The unrefined pose as it is judged (`before_refinement`): after the clearance step when it ran."""
        return self.unrefined_placed if self.unrefined_placed is not None else self.unrefined


@dataclass
class QueryFrames:
    """The localised query frames (world 4x4) per role, as localised and, where the local
    registration moved them, as registered."""
    localised: dict[str, Pose] = field(default_factory=dict)
    registered: dict[str, Pose] = field(default_factory=dict)

    def final(self, role: str) -> Pose | None:
        return self.registered.get(role, self.localised.get(role))

    def origin(self, role: str) -> np.ndarray | None:
        pose = self.final(role)
        return None if pose is None else np.asarray(pose, float)[:3, 3]


@dataclass
class StepRecords:
    """What each step measured (free-form per step: losses, seconds, shifts, the demo it used)."""
    localisation: dict | None = None     # parent_loss, child_loss, parent_seconds, child_seconds[, from]
    registration: dict | None = None     # accepted, demo, parent / child shifts, seconds
    refinement: dict | None = None       # energies, shift_m, rotation_deg, seconds
    clearance: dict | None = None        # push_m, overlap_m, residual_m, cleared, seconds
    unrefined_clearance: dict | None = None
    segmentation: dict | None = None     # eval.observation=scene: clusters, roles, precision / recall, correct
    method: dict = field(default_factory=dict)   # anything else the method reported (a baseline's measures)


@dataclass
class Judgement:
    """One released pose judged by the success check (`rndf.tasks.success.check_success`), with
    its relation errors (`rndf.evaluation.relational.relation_errors`)."""
    success: bool = False
    spec_success: bool = False          # the supplementary's rule: contact, upright, falls away
    contact: bool = False
    upright: bool = False
    no_penetration: bool = False
    in_place: bool = False
    fell_away: bool | None = None
    upright_angle_deg: float | None = None
    penetration_m: float | None = None
    touches_parent: bool | None = None
    touches_table: bool | None = None
    placed_child_pose: Pose | None = None    # where the child was released
    final_child_pose: Pose | None = None     # where it settled
    placement: dict = field(default_factory=dict)   # what the placement criterion measured
    relation_err_m: float | None = None
    relation_err_deg: float | None = None
    no_distractor_contact: bool = True       # with distractors on the table (eval.distractors)
    touched_distractors: int = 0

    @classmethod
    def from_result(cls, result, relation_errors: Mapping | None = None) -> "Judgement":
        """From a `SuccessResult` (and the pose's relation errors)."""
        d = result.to_dict()
        return cls(**{k: d[k] for k in _names(cls) if k in d}, **dict(relation_errors or {}))

    @property
    def held(self) -> bool:
        """Success without the placement criterion (held by the parent, anywhere)."""
        return bool(self.contact and self.upright and self.no_penetration)

    def criterion(self, name: str) -> bool:
        return bool(getattr(self, name))


@dataclass
class TrialRecord:
    trial: int
    seed: int
    record_version: int = RECORD_VERSION
    parent: str | None = None           # instance names
    child: str | None = None
    parent_pose: Pose | None = None     # as observed
    child_pose: Pose | None = None
    parent_judged_pose: Pose | None = None   # where the parent stands when success is judged
    T_B: Pose | None = None             # the motion judged: poses.placed, else poses.predicted
    poses: StagePoses = field(default_factory=StagePoses)
    frames: QueryFrames = field(default_factory=QueryFrames)
    steps: StepRecords = field(default_factory=StepRecords)
    judged: Judgement = field(default_factory=Judgement)
    before_refinement: Judgement | None = None   # a refining method's unrefined pose, judged
    parent_frame_err_m: float | None = None      # rndf.evaluation.relational.frame_errors
    child_frame_err_m: float | None = None
    inference_seconds: float | None = None
    judge_seconds: float | None = None
    seconds: float = 0.0
    error: str | None = None            # why the trial has no judged prediction
    traceback: str | None = None
    recordings: list[str] = field(default_factory=list)
    # eval.execution robot / grasp: what the robot did (rndf.evaluation.execution; None: teleported)
    execution: dict | None = None

    @property
    def success(self) -> bool:
        return bool(self.judged.success)

    def outcome(self) -> dict:
        """The outcome a recording keeps: the verdict, each criterion's and the error."""
        j = self.judged
        out = {k: getattr(j, k) for k in ("success", "contact", "upright", "no_penetration", "in_place",
                                         "no_distractor_contact",
                                         "upright_angle_deg", "penetration_m", "fell_away", "touches_parent",
                                         "touches_table")}
        return {**out, **({"error": self.error} if self.error else {})}

    def to_json(self) -> dict:
        d = asdict(self)
        if d["execution"] is None:      # a teleported trial's record as it always was
            del d["execution"]
        return d

    @classmethod
    def from_json(cls, d: Mapping) -> "TrialRecord":
        version = d.get("record_version", 1)
        if version == 2:
            return _from_v2(d)
        if version != RECORD_VERSION:
            raise RndfError(f"trial record version {version} (trial {d.get('trial')}): this code reads versions 2 "
                            f"and {RECORD_VERSION}; evaluate the run again")
        d = dict(d)
        before = d.pop("before_refinement", None)
        return cls(**{k: v for k, v in d.items() if k not in _BLOCKS},
                   poses=StagePoses(**d.get("poses", {})), frames=QueryFrames(**d.get("frames", {})),
                   steps=StepRecords(**d.get("steps", {})), judged=Judgement(**d.get("judged", {})),
                   before_refinement=None if before is None else Judgement(**before))


_BLOCKS = ("poses", "frames", "steps", "judged", "before_refinement")


def _names(cls) -> set[str]:
    return {f.name for f in fields(cls)}


def _from_v2(d: Mapping) -> TrialRecord:
    """A version-2 record: the judged outcome as top-level keys, the chain's poses as
    `info["T_B_before_*"]`, the query frames as `info["<role>_query_pose[_before_registration]"]`."""
    info = dict(d.get("info", {}))
    T_B = d.get("T_B")
    placed = T_B if "T_B_before_placement" in info else None
    predicted = info.get("T_B_before_placement", T_B)
    refining = "T_B_before_refinement" in info
    if "T_B_before_refinement_before_placement" in info:
        unrefined, unrefined_placed = info["T_B_before_refinement_before_placement"], info["T_B_before_refinement"]
    else:
        unrefined, unrefined_placed = info.get("T_B_before_refinement"), None
    localised = registered = None
    if "parent_loss" in info:                 # an R-NDF chain
        last = unrefined if refining else predicted
        if "T_B_before_registration" in info:
            localised, registered = info["T_B_before_registration"], last
        else:
            localised = last
    poses = StagePoses(localised, registered, predicted if refining else None, predicted, placed, unrefined_placed)
    frames = QueryFrames()
    for role in ("parent", "child"):
        if f"{role}_query_pose_before_registration" in info:
            frames.localised[role] = info[f"{role}_query_pose_before_registration"]
            frames.registered[role] = info[f"{role}_query_pose"]
        elif f"{role}_query_pose" in info:
            frames.localised[role] = info[f"{role}_query_pose"]
    steps = StepRecords(registration=info.get("registration"), clearance=info.get("placement"),
                        unrefined_clearance=info.get("placement_before_refinement"))
    loc = {f"{role}_{what}": info[f"{role}_{key}"] for role in ("parent", "child")
           for what, key in (("loss", "loss"), ("seconds", "localise_seconds")) if f"{role}_{key}" in info}
    if "localisations_from" in info:
        loc["from"] = info["localisations_from"]
    steps.localisation = loc or None
    if "energies" in info or "refine_seconds" in info:
        steps.refinement = {k: info[f"refine_{k}"] for k in ("shift_m", "rotation_deg", "seconds")
                            if f"refine_{k}" in info}
        steps.refinement["energies"] = info.get("energies")
    known = {"T_B_before_placement", "T_B_before_registration", "T_B_before_refinement",
             "T_B_before_refinement_before_placement", "placement", "placement_before_refinement", "registration",
             "energies", "localisations_from", *(f"refine_{k}" for k in ("shift_m", "rotation_deg", "seconds")),
             *(f"{r}_{k}" for r in ("parent", "child") for k in ("loss", "localise_seconds", "query_pose",
                                                                 "query_origin", "query_pose_before_registration",
                                                                 "query_origin_before_registration"))}
    steps.method = {k: v for k, v in info.items() if k not in known}
    if "T_B" in d and "in_place" not in d:
        raise RndfError(f"trial {d.get('trial')}: a version-2 record judged before the placement criterion "
                        "(no in_place): evaluate the run again")
    judged_keys = _names(Judgement)
    judged = Judgement(**{k: d[k] for k in judged_keys if k in d})
    before = d.get("before_refinement")
    return TrialRecord(
        trial=int(d["trial"]), seed=int(d["seed"]), parent=d.get("parent"), child=d.get("child"),
        parent_pose=d.get("parent_pose"), child_pose=d.get("child_pose"),
        parent_judged_pose=d.get("parent_judged_pose"), T_B=T_B, poses=poses, frames=frames, steps=steps,
        judged=judged, before_refinement=None if before is None else Judgement(
            **{k: before[k] for k in judged_keys if k in before}),
        parent_frame_err_m=d.get("parent_frame_err_m"), child_frame_err_m=d.get("child_frame_err_m"),
        inference_seconds=d.get("inference_seconds"), judge_seconds=d.get("judge_seconds"),
        seconds=float(d.get("seconds", 0.0)), error=d.get("error"), traceback=d.get("traceback"),
        recordings=list(d.get("recordings", [])))

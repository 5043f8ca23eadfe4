"""Trials of a relational task in PyBullet: pose the objects, observe, predict T_B, check success.

Pose modes (the parent always ends upright on the table when judged):
  upright         both upright with random yaws, the child on the table beside the parent;
  arbitrary       the child in a uniformly random orientation held in the air, the parent upright;
  both_arbitrary  both in random orientations in the air; the predicted relative pose is judged
                  with the parent re-posed upright and the child placed relative to it.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np

from rndf.errors import RndfError
from rndf.evaluation.predictors import Observation, Predictor
from rndf.evaluation.records import Judgement, QueryFrames, TrialRecord
from rndf.geometry import make_pose, random_rotation, transform_points, yaw_rotation
from rndf.io import rng_for
from rndf.objects.instance import ObjectInstance
from rndf.sim import Scene, cameras_from_config
from rndf.tasks.placement import peg_frames
from rndf.tasks.relations import RELATIONS
from rndf.tasks.spec import TaskSpec
from rndf.tasks.success import CRITERIA, check_success

POSE_MODES = ("upright", "arbitrary", "both_arbitrary")

@dataclass
class TrialSetup:
    parent: ObjectInstance
    child: ObjectInstance
    parent_pose: np.ndarray        # as observed
    child_pose: np.ndarray
    parent_judged: np.ndarray      # where the parent stands when success is judged
    distractors: tuple = ()        # (instance, pose) of other objects on the table (eval.distractors)


def _in_air(inst: ObjectInstance, R: np.ndarray, centre: np.ndarray) -> np.ndarray:
    lo, hi = (np.asarray(b, float) for b in inst.meta["bounds"])
    return make_pose(R, centre - R @ ((lo + hi) / 2))


def trial_setup(scene: Scene, mode: str, parents: Sequence[ObjectInstance],
                children: Sequence[ObjectInstance], rng: np.random.Generator) -> TrialSetup:
    if mode not in POSE_MODES:
        raise RndfError(f"eval.pose must be one of {', '.join(POSE_MODES)}, not '{mode}'")
    parent = parents[int(rng.integers(len(parents)))]
    child = children[int(rng.integers(len(children)))]
    x0, y0 = scene.cfg["table"]["center"]
    top = scene.table_top
    p_xy = np.array([x0 + rng.uniform(-0.05, 0.05), y0 - 0.1 + rng.uniform(-0.03, 0.03)])
    c_xy = np.array([x0 + rng.uniform(-0.05, 0.05), y0 + 0.18 + rng.uniform(-0.03, 0.03)])
    upright_parent = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (*p_xy, top))
    if mode == "both_arbitrary":
        parent_pose = _in_air(parent, random_rotation(rng), np.array([*p_xy, top + 0.2]))
    else:
        parent_pose = upright_parent
    if mode == "upright":
        child_pose = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (*c_xy, top))
    else:
        child_pose = _in_air(child, random_rotation(rng), np.array([*c_xy, top + 0.15]))
    return TrialSetup(parent, child, parent_pose, child_pose, upright_parent)


def setup_matches(setup: TrialSetup, record: TrialRecord) -> bool:
    """Whether a trial record is of this setup: the same pair of instances at the same poses."""
    return (record.parent, record.child) == (setup.parent.name, setup.child.name) and bool(
        np.allclose(record.parent_pose, setup.parent_pose) and np.allclose(record.child_pose, setup.child_pose))


def observe_views(scene: Scene, setup: TrialSetup):
    """The two segmented clouds (parent, child) and the depth views they came from
    (`rndf.sim.DepthViews`, objects labelled `parent` and `child`)."""
    pb = scene.add_object(setup.parent, setup.parent_pose, fixed=True)
    cb = scene.add_object(setup.child, setup.child_pose, fixed=True)
    try:
        clouds, views = scene.observe_views(cameras_from_config(scene.cfg["cameras"]), [pb, cb],
                                            max_dist_from_mean=scene.cfg["max_dist_from_mean"],
                                            names={pb: "parent", cb: "child"})
    finally:
        scene.remove(cb)
        scene.remove(pb)
    for body, inst in ((pb, setup.parent), (cb, setup.child)):
        if len(clouds[body]) < 64:
            raise RndfError(f"{inst.name}: {len(clouds[body])} segmented points (empty segmentation: "
                            "the object is out of view of the cameras)")
    return clouds[pb], clouds[cb], views


def observe_pair(scene: Scene, setup: TrialSetup) -> tuple[np.ndarray, np.ndarray]:
    return observe_views(scene, setup)[:2]


def frame_errors(task: TaskSpec, setup: TrialSetup, frames: QueryFrames) -> dict:
    """Where a relational prediction went wrong, from the true poses and semantic frames.

    For predictors that report their localised query frames (`frames`; the registered ones where
    registered): `child_frame_err_m`, the distance from the child's query origin to the child's
    relation frame origin (x_AB sits there in the demos: the handle centre, the bowl's or bottle's
    bottom); `parent_frame_err_m`, the distance from the parent's query origin to the line the
    child frame must reach (the relation kind's `line`: the peg's axis for `hang`, the parent
    frame's axis for `rest_on`; along-line placement is left out, it varies between demos by design)."""
    out = {}
    if (child := frames.origin("child")) is not None:
        origin, _ = setup.child.frame(task.relation.child_frame)
        truth = transform_points(setup.child_pose, origin[None])[0]
        out["child_frame_err_m"] = float(np.linalg.norm(child - truth))
    if (parent := frames.origin("parent")) is not None:
        origin, axis = RELATIONS[task.relation.kind].line(setup.parent, task.relation)
        point = transform_points(setup.parent_pose, origin[None])[0]
        direction = setup.parent_pose[:3, :3] @ (axis / np.linalg.norm(axis))
        d = parent - point
        out["parent_frame_err_m"] = float(np.linalg.norm(d - d.dot(direction) * direction))
    return out


def _placed_child_frame(task: TaskSpec, setup: TrialSetup, T_B) -> tuple[np.ndarray, np.ndarray]:
    """The child's relation frame (origin, unit axis) moved by T_B, in the parent's frame."""
    placed = np.linalg.inv(setup.parent_pose) @ np.asarray(T_B, float) @ setup.child_pose
    c_origin, c_axis = setup.child.frame(task.relation.child_frame)
    return placed[:3, :3] @ c_origin + placed[:3, 3], placed[:3, :3] @ (c_axis / np.linalg.norm(c_axis))


def relation_errors(task: TaskSpec, setup: TrialSetup, T_B) -> dict:
    """How far moving the child by T_B is from the task's oracle relation, in the parent's frame.

    The oracle leaves some freedom (where along the peg, which way through the handle, the spin
    of a bowl or bottle about its axis, the resting height found by collision), so the pose is
    compared with the set of oracle placements rather than one of them (the relation kind's
    `miss`): `relation_err_m`, the distance from the placed child frame origin to the peg segment
    the demos use (`hang`; the `along` range of the base -> tip axis) or to the parent frame's axis
    (`rest_on`; the height along it is left out); `relation_err_deg`, the angle between the placed
    child frame axis and the peg's axis (either way through) or the parent frame's axis reversed
    (`rest_on`)."""
    rel = task.relation
    point, axis = _placed_child_frame(task, setup, T_B)
    dist, cos = RELATIONS[rel.kind].miss(setup.parent, rel, point, axis)
    return {"relation_err_m": dist, "relation_err_deg": float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))}


def candidate_pegs(task: TaskSpec, setup: TrialSetup, candidates_T_B, within: float = 0.03) -> list[int | None]:
    """For a hang task, the peg (`rndf.tasks.placement.peg_frames`: 0 the demos', then _1, _2, ...)
    each candidate T_B hangs the child on: the one whose segment passes nearest the placed child
    frame's origin, None where none passes within `within` metres."""
    from dataclasses import replace

    rel = task.relation
    pegs = peg_frames(rel, setup.parent)
    out = []
    for T_B in candidates_T_B:
        point, axis = _placed_child_frame(task, setup, T_B)
        dist = [RELATIONS[rel.kind].miss(setup.parent, replace(rel, parent_base_frame=b, parent_frame=t), point,
                                         axis)[0] for b, t in pegs]
        k = int(np.argmin(dist))
        out.append(k if dist[k] <= within else None)
    return out


def judge_relation(scene: Scene, task: TaskSpec, setup: TrialSetup, T_B, trace=None, trace_every: int = 10):
    """The success check of moving the child by T_B: the parent re-posed where it is judged
    (`setup.parent_judged`) and the child placed relative to it as T_B places it."""
    predicted = np.asarray(T_B) @ setup.child_pose
    child_judged = setup.parent_judged @ np.linalg.inv(setup.parent_pose) @ predicted
    return check_success(scene, setup.parent, setup.child, setup.parent_judged, child_judged, task.success,
                         trace=trace, trace_every=trace_every, relation=task.relation, obstacles=setup.distractors)


def judgement(scene: Scene, task: TaskSpec, setup: TrialSetup, T_B, trace=None, trace_every: int = 10) -> Judgement:
    """`judge_relation` of T_B with the pose's relation errors, as a record keeps it."""
    result = judge_relation(scene, task, setup, T_B, trace, trace_every)
    return Judgement.from_result(result, relation_errors(task, setup, T_B))


# place(T_B, parent_points, child_points, views) -> (placed T_B, info): the final step after a
# method's prediction (the clearance step, `rndf.inference.clearance.resolve_overlap`)
Placer = Callable[[np.ndarray, np.ndarray, np.ndarray, object], tuple[np.ndarray, dict]]


def clearance_placer(settings=None) -> Placer:
    """The clearance step as a `Placer`: its info has the push, the overlap before and after it."""
    from rndf.inference.clearance import resolve_overlap

    def place(T_B, parent_points, child_points, views):
        t0 = time.perf_counter()
        res = resolve_overlap(T_B, parent_points, child_points, views, settings)
        return res.T_B, {"push_m": res.push.tolist(), "overlap_m": res.overlap_m, "residual_m": res.residual_m,
                         "cleared": res.cleared, "seconds": time.perf_counter() - t0}
    return place


def spec_success_rate(judged: Sequence[Judgement]) -> float | None:
    """Success by the supplementary's criteria alone (A5: contact, upright, and the child falling away
    with the parent turned over), without this check's limit on the overlap at the released pose
    (`max_penetration`, 5 mm): the paper's rule, for comparison only. In PyBullet the flip test
    alone passes children sunk 1.5 cm into a peg or a container's floor
    (benchmarks/sinking_detection.py), so this overstates success. None without trials."""
    return float(np.mean([j.spec_success for j in judged])) if judged else None


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> list[float]:
    """The Wilson score interval of a success rate (scipy's binomtest); [0, 1] without trials."""
    if n == 0:
        return [0.0, 1.0]
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return [float(ci.low), float(ci.high)]


def held_success_rate(judged: Sequence[Judgement]) -> float | None:
    """Success without the placement criterion (contact, upright, the overlap limit and the flip
    test: held by the parent, anywhere): shows what `in_place` changes. None without trials."""
    return float(np.mean([j.held for j in judged])) if judged else None


def run_trial(scene: Scene, task: TaskSpec, mode: str, predict: Predictor, parents, children,
              seed: int, index: int, recorder=None, place: Placer | None = None, observer=None,
              execute=None) -> TrialRecord:
    """One trial; any failure (bad cloud, failed inference) is recorded, never raised.

    `place`, when given, is applied to the prediction before it is judged (`poses.placed`) and to a
    refining method's unrefined pose before that is judged (`poses.unrefined_placed`).

    With a `recorder` (`rndf.recording.TrialRecording`, or one of the recorders it holds) the
    clouds, the optimisation (for predictors that record: `records`), the prediction, the
    physics of the success check and the outcome are recorded. `observer`
    (`rndf.evaluation.observation.SceneObserver`): what the method observes instead of the two
    segmented clouds (None: those). `execute` (`rndf.evaluation.execution.RobotExecution`): how the
    prediction is carried out before it is judged (None: teleported)."""
    rng = rng_for(seed, "evaluate", task.name, mode, index)
    t0 = time.perf_counter()
    record = TrialRecord(trial=index, seed=int(seed))
    child_points, T_B = np.zeros((0, 3)), None
    try:
        setup = trial_setup(scene, mode, parents, children, rng)
        record.parent, record.child = setup.parent.name, setup.child.name
        record.parent_pose, record.child_pose = setup.parent_pose.tolist(), setup.child_pose.tolist()
        record.parent_judged_pose = setup.parent_judged.tolist()
        segmentation = None
        if observer is None:
            parent_points, child_points, views = observe_views(scene, setup)
        else:
            # streams of their own: the trial's set-up and inference seed are those without them
            setup = observer.setup(scene, setup, rng_for(seed, "evaluate", task.name, mode, index, "distractors"))
            parent_points, child_points, views, segmentation = observer.observe(
                scene, setup, int(rng_for(seed, "evaluate", task.name, mode, index, "segmentation").integers(1 << 30)))
        if recorder is not None:
            recorder.clouds(parent_points, child_points)
        t1 = time.perf_counter()
        obs = Observation(parent_points, child_points, int(rng.integers(1 << 30)), index, views,
                          truth=setup if predict.uses_truth else None,
                          matches_record=lambda rec: setup_matches(setup, rec), support_z=scene.table_top)
        pred = predict.predict(obs, recorder if predict.records else None)
        poses, steps = pred.poses, pred.steps
        if poses.predicted is None:
            poses.predicted = np.asarray(pred.T_B).tolist()
        T_B = np.asarray(pred.T_B, float)
        if place is not None:
            T_B, steps.clearance = place(T_B, parent_points, child_points, views)
            poses.placed = np.asarray(T_B).tolist()
            if poses.unrefined is not None:
                placed, steps.unrefined_clearance = place(np.asarray(poses.unrefined, float), parent_points,
                                                          child_points, views)
                poses.unrefined_placed = np.asarray(placed).tolist()
        record.inference_seconds = time.perf_counter() - t1
        steps.segmentation = segmentation
        record.T_B, record.poses, record.frames, record.steps = np.asarray(T_B).tolist(), poses, pred.frames, steps
        errors = frame_errors(task, setup, pred.frames)
        record.parent_frame_err_m, record.child_frame_err_m = (errors.get(k) for k in FRAME_ERRORS)
        trace = None
        if recorder is not None:
            if hasattr(recorder, "prediction"):
                recorder.prediction(T_B)
            trace = getattr(recorder, "sim_trace", None)
        t2 = time.perf_counter()
        if execute is None:
            record.judged = judgement(scene, task, setup, T_B, trace, getattr(recorder, "trace_every", 10))
        else:
            exec_seed = int(rng_for(seed, "evaluate", task.name, mode, index, "execution").integers(1 << 30))
            record.judged, record.execution = execute(scene, task, setup, T_B, parent_points, child_points,
                                                      exec_seed, trace, getattr(recorder, "trace_every", 10),
                                                      getattr(recorder, "robot_trace", None))
        record.judge_seconds = time.perf_counter() - t2
        candidates = (steps.localisation or {}).get("candidates")
        if candidates and task.relation.kind == "hang":
            steps.localisation["candidate_pegs"] = candidate_pegs(task, setup, [c["T_B"] for c in candidates])
            steps.localisation["n_pegs"] = len(peg_frames(task.relation, setup.parent))
        if (unrefined := poses.judged_unrefined) is not None:
            record.before_refinement = judgement(scene, task, setup, unrefined)
    except Exception as exc:   # noqa: BLE001 - a failed trial is data, not a crash
        record.error = f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, RndfError):
            record.traceback = traceback.format_exc(limit=5)
        record.judged = Judgement()
    if recorder is not None:
        recorder.outcome(T_B, child_points, record.outcome())
        closed = recorder.close()
        record.recordings = [str(p) for p in (closed if isinstance(closed, list) else [closed])]
    record.seconds = time.perf_counter() - t0
    return record


def energy_curve(records: Sequence[TrialRecord]) -> dict:
    """A refining method's energies along its steps: the mean over the trials at each step (the
    start first), the fraction of trials whose energy fell at every step, and the refinement's
    seconds per trial where recorded; {} without energies."""
    refined = [r.steps.refinement for r in records if r.steps.refinement]
    curves = [ref["energies"] for ref in refined if ref.get("energies")]
    if not curves or len({len(c) for c in curves}) != 1:
        return {}
    e = np.asarray(curves, float)
    refine = [ref["seconds"] for ref in refined if "seconds" in ref]
    return {"energy_curve": e.mean(0).tolist(),
            "energy_fell_every_step": float(np.mean(np.all(np.diff(e, axis=1) < 0, axis=1))),
            "energy_trials": len(curves), **({"refine_seconds_per_trial": float(np.mean(refine))} if refine else {})}


def candidates_summary(records: Sequence[TrialRecord]) -> dict:
    """Where the localisation kept several candidates: how many per trial, and for a hang task on a
    parent of several pegs how many distinct pegs they cover and in how many trials all of them
    (`candidate_pegs`); {} without candidates."""
    loc = [r.steps.localisation for r in records if r.steps.localisation and r.steps.localisation.get("candidates")]
    if not loc:
        return {}
    out = {"trials": len(loc), "mean_candidates": float(np.mean([len(x["candidates"]) for x in loc]))}
    pegs = [x for x in loc if "candidate_pegs" in x]
    if pegs:
        covered = [len({p for p in x["candidate_pegs"] if p is not None}) for x in pegs]
        out.update(mean_pegs_covered=float(np.mean(covered)),
                   all_pegs_covered=float(np.mean([c == x["n_pegs"] for c, x in zip(covered, pegs)])),
                   mean_pegs=float(np.mean([x["n_pegs"] for x in pegs])))
    return {"candidates": out}


def placement_summary(records: Sequence[TrialRecord]) -> dict:
    """The clearance step over the trials: how many it moved, the median push of those, how many it
    cleared, its seconds per trial; {} where no trial was placed."""
    placed = [r.steps.clearance for r in records if r.steps.clearance is not None]
    if not placed:
        return {}
    pushes = [float(np.linalg.norm(p["push_m"])) for p in placed]
    moved = [d for d in pushes if d > 0]
    return {"placement": {"trials": len(placed), "moved": len(moved),
                          "median_push_m": float(np.median(moved)) if moved else 0.0,
                          "not_cleared": int(sum(not p["cleared"] for p in placed)),
                          "seconds_per_trial": float(np.mean([p["seconds"] for p in placed]))}}


def registration_summary(records: Sequence[TrialRecord]) -> dict:
    """The local registration over the trials: how many it registered (a demo accepted), the median
    shift of each frame in those, its seconds per trial; {} where no trial was registered."""
    done = [r.steps.registration for r in records if r.steps.registration is not None]
    if not done:
        return {}
    accepted = [d for d in done if d.get("accepted")]
    shift = lambda role: float(np.median([d[role]["shift_m"] for d in accepted])) if accepted else 0.0  # noqa: E731
    return {"registration": {"trials": len(done), "accepted": len(accepted),
                             "median_parent_shift_m": shift("parent"), "median_child_shift_m": shift("child"),
                             "seconds_per_trial": float(np.mean([d["seconds"] for d in done]))}}


def _if_known(key: str, value) -> dict:
    return {} if value is None else {key: value}


FRAME_ERRORS = ("parent_frame_err_m", "child_frame_err_m")       # TrialRecord fields
RELATION_ERRORS = ("relation_err_m", "relation_err_deg")         # Judgement fields


def medians(items: Sequence[object], keys: Sequence[str]) -> dict:
    """`median_<key>` of each attribute over the items where it is known; keys none knows are left out."""
    return {f"median_{k}": float(np.median(v)) for k in keys
            if (v := [x for i in items if (x := getattr(i, k, None)) is not None])}


def rate(judged: Sequence[Judgement], criterion: str) -> float:
    return float(np.mean([j.criterion(criterion) for j in judged])) if judged else 0.0


def judged_criteria(records: Sequence[TrialRecord]) -> tuple[str, ...]:
    """The criteria a run's figures list: `no_distractor_contact` only where its trials had distractors."""
    cluttered = any(r.steps.segmentation is not None and r.steps.segmentation["distractors"] for r in records)
    return CRITERIA if cluttered else tuple(c for c in CRITERIA if c != "no_distractor_contact")


def summarise(records: Sequence[TrialRecord], task: str, mode: str, method: str) -> dict:
    n = len(records)
    judged = [r.judged for r in records]
    criteria = judged_criteria(records)
    inference = [r.inference_seconds for r in records if r.inference_seconds is not None]
    diagnostics = {**medians(records, FRAME_ERRORS), **medians(judged, RELATION_ERRORS)}
    paired = {}
    if refined := [r for r in records if r.before_refinement is not None]:
        unrefined = [r.before_refinement for r in refined]
        now, then = [r.success for r in refined], [u.success for u in unrefined]
        paired = {"before_refinement": {"n_trials": len(refined), "success_rate": rate(unrefined, "success"),
                                        **_if_known("spec_success_rate", spec_success_rate(unrefined)),
                                        "rates": {c: rate(unrefined, c) for c in criteria},
                                        **medians(unrefined, RELATION_ERRORS),
                                        "gained": int(sum(a and not b for a, b in zip(now, then))),
                                        "lost": int(sum(b and not a for a, b in zip(now, then)))}}
    return {"task": task, "pose": mode, "method": method, "n_trials": n, **paired, **energy_curve(records),
            **registration_summary(records), **placement_summary(records), **candidates_summary(records),
            "success_rate": rate(judged, "success"),
            "success_ci95": wilson_interval(sum(r.success for r in records), n),
            **_if_known("spec_success_rate", spec_success_rate(judged)),
            **_if_known("held_success_rate", held_success_rate(judged)),
            "rates": {c: rate(judged, c) for c in criteria},
            "failures": {c: int(sum(not j.criterion(c) for j in judged)) for c in criteria},
            "errors": int(sum(r.error is not None for r in records)),
            "seconds_per_trial": float(np.mean([r.seconds for r in records])) if n else 0.0,
            "inference_seconds_per_trial": float(np.mean(inference)) if inference else 0.0, **diagnostics}


def run_trials(task: TaskSpec, mode: str, predict: Predictor, parents, children, scene_cfg: Mapping,
               n_trials: int, seed: int, on_trial: Callable[[dict], None] | None = None,
               recorder_for: Callable[[int], object] | None = None,
               done: Mapping[int, TrialRecord] | None = None, place: Placer | None = None,
               map_trials: Callable[[list[int]], Iterable[TrialRecord]] | None = None,
               indices: Sequence[int] | None = None, observer=None, execute=None) -> list[TrialRecord]:
    """Trials 0..n_trials-1; those in `done` (index -> record, from an interrupted run of the same
    setting) are taken as they are: a trial's randomness depends only on (seed, task, mode, index).
    `place`: see `run_trial`. `map_trials(indices)`, when given, judges the trials elsewhere (other
    processes, `pipelines.evaluate`'s `eval.workers`) and yields their records in that order;
    `predict`, `recorder_for` and `place` are then unused. `indices` (of 0..n_trials-1) judges
    those trials only (a shard of the run). `observer`, `execute`: see `run_trial`."""
    if mode not in POSE_MODES:
        raise RndfError(f"eval.pose must be one of {', '.join(POSE_MODES)}, not '{mode}'")
    done = done or {}
    wanted = list(range(n_trials)) if indices is None else list(indices)
    todo = [i for i in wanted if i not in done]
    fresh: dict[int, TrialRecord] = {}

    def judged(records: Iterable[TrialRecord]) -> None:
        for rec in records:
            fresh[rec.trial] = rec
            if on_trial is not None:
                on_trial(rec)

    if map_trials is not None:
        judged(map_trials(todo))
    else:
        with Scene(scene_cfg) as scene:
            judged(run_trial(scene, task, mode, predict, parents, children, seed, i,
                             recorder_for(i) if recorder_for is not None else None, place, observer, execute)
                    for i in todo)
    return [done[i] if i in done else fresh[i] for i in wanted]


def markdown_table(metrics: Sequence[dict]) -> str:
    rows = ["| task | pose | method | success | contact | upright | no penetration | in place | trials | s / trial |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for m in metrics:
        r = m["rates"]
        rows.append(f"| {m['task']} | {m['pose']} | {m['method']} | {100 * m['success_rate']:.0f}% | "
                    f"{100 * r['contact']:.0f}% | {100 * r['upright']:.0f}% | "
                    f"{100 * r['no_penetration']:.0f}% | {100 * r.get('in_place', 1.0):.0f}% | {m['n_trials']} | "
                    f"{m['seconds_per_trial']:.2f} |")
    return "\n".join(rows)

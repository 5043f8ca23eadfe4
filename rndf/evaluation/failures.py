"""Why the trials of an evaluation failed: failure modes per criterion, and whether it was a
localisation that missed or a relative pose that was close and still did not hold.

    python -m rndf.evaluation.failures metrics/matrix/mug_on_rack/upright/rndf_ebm [DIR ...] [--near 0.015]

Reads each directory's `trials.jsonl` (or the `trials.partial.jsonl` of a run still going).
Modes are exclusive, in the check's order: `error` (no prediction), `segmentation` (in an
unsegmented scene, the parent's or the child's cluster was mostly another object), `no_penetration` (the
released child overlaps or interlocks with the parent), `contact` (it did not end on the parent),
`upright` (it ended tilted), `in_place` (held, but not where the task puts it: the peg not through
the handle, the bowl off the rim, the bottle outside the container), `no_distractor_contact` (it
settled against one of the distractors on the table). A failure is `localised` when both query origins were within `near`
of their true frames (`parent_frame_err_m`, `child_frame_err_m`): the remaining error is in the
relative pose itself, not in finding the parts. For a refining method (`before_refinement` in the
records) the same is counted for the unrefined prediction, with the trials gained and lost.
The median relation errors (`rndf.evaluation.relational.relation_errors`: the placed child frame
against the oracle's placements, cm and degrees) come from the records; for runs recorded before
trials carried them, `--objects-dir data/objects` computes them from each trial's poses and T_B.
"success, spec's criteria" leaves out the check's limit on the overlap at the released pose
(`rndf.evaluation.relational.spec_success_rate`): the figure comparable with the paper's.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from rndf.errors import RndfError
from rndf.evaluation.records import Judgement, TrialRecord
from rndf.evaluation.relational import RELATION_ERRORS, medians, spec_success_rate

MODES = ("error", "segmentation", "planning", "grasp", "dropped", "no_penetration", "contact", "upright", "in_place",
         "no_distractor_contact")


def failure_mode(judged: Judgement, error: str | None = None, segmentation: dict | None = None,
                 execution: dict | None = None) -> str | None:
    """The first criterion a judged pose failed, in the check's order; None for a success. A trial
    of an unsegmented scene (`segmentation`, its record) whose parent or child cluster was mostly
    another object fails as `segmentation`; a robot that did not get to release the child
    (`execution`, its record) fails as planning, grasp or dropped."""
    if judged.success:
        return None
    if error is not None:
        return "error"
    if segmentation is not None and not segmentation["correct"]:
        return "segmentation"
    if execution is not None and execution.get("failed"):
        return execution["failed"]
    for c in ("no_penetration", "contact", "upright", "in_place", "no_distractor_contact"):
        if not judged.criterion(c):
            return c
    return "error"   # judged failed without a failed criterion: count it, do not hide it


def read_trials(run_dir: str | Path) -> list[TrialRecord]:
    """A run's records: its trials.jsonl, or the partial log of a run still going."""
    from rndf.evaluation.trial_log import PARTIAL, read_partial_log, read_records

    d = Path(run_dir)
    path, partial = d / "trials.jsonl", d / PARTIAL
    if not path.is_file() and partial.is_file():
        return read_partial_log(partial)[1]
    if path.is_file():
        return read_records(path)
    raise RndfError(f"{d}: no trials.jsonl or {PARTIAL}; run pipelines.evaluate with eval.out_dir={d}")


def add_relation_errors(records: Sequence[TrialRecord], task_name: str, objects_dir: str | Path) -> None:
    """Fill in the relation errors (and those of `before_refinement`) where a record lacks them,
    from its instances (by name under objects_dir/<category>/), poses and T_B."""
    from rndf.evaluation.relational import TrialSetup, relation_errors
    from rndf.objects.instance import ObjectInstance
    from rndf.tasks import load_task

    task, instances = load_task(task_name), {}

    def instance(category: str, name: str) -> ObjectInstance:
        if (category, name) not in instances:
            path = Path(objects_dir) / category / f"{name}.json"
            if not path.is_file():
                raise RndfError(f"{path} does not exist: --objects-dir must hold the instances the trials used")
            instances[category, name] = ObjectInstance.load(path)
        return instances[category, name]

    for r in records:
        if r.T_B is None:
            continue
        setup = TrialSetup(instance(task.parent, r.parent), instance(task.child, r.child),
                           np.asarray(r.parent_pose), np.asarray(r.child_pose), np.asarray(r.parent_pose))
        for judged, T_B in ((r.judged, r.T_B), (r.before_refinement, r.poses.judged_unrefined)):
            if judged is not None and T_B is not None and judged.relation_err_m is None:
                for k, v in relation_errors(task, setup, T_B).items():
                    setattr(judged, k, v)


def task_of(run_dir: str | Path) -> str:
    metrics = Path(run_dir) / "metrics.json"
    if not metrics.is_file():
        raise RndfError(f"{run_dir}: no metrics.json (a run still going?) to say its task; pass --task")
    return json.loads(metrics.read_text())["task"]


def _summary(rows: Sequence[tuple[Judgement, TrialRecord, str | None]], near: float) -> dict:
    """Counts per mode and localised failures of judged poses, each with its trial's record (the
    localisation errors) and the error that left it unjudged."""
    modes = [failure_mode(j, e, r.steps.segmentation, r.execution) for j, r, e in rows]
    fails = [r for (_, r, _), m in zip(rows, modes) if m is not None]
    localised = sum(r.parent_frame_err_m is not None and r.child_frame_err_m is not None
                    and r.parent_frame_err_m <= near and r.child_frame_err_m <= near for r in fails)
    judged = [j for j, _, _ in rows]
    return {"n_trials": len(rows), "successes": sum(m is None for m in modes),
            "failures": {m: sum(x == m for x in modes) for m in MODES},
            "localised_failures": int(localised), "spec_success_rate": spec_success_rate(judged),
            **medians(judged, RELATION_ERRORS)}


def failure_modes(records: Sequence[TrialRecord], near: float = 0.015) -> dict:
    """Counts per mode, localised failures, and median frame errors of successes and failures."""
    def med(key: str, ok: bool) -> float | None:
        v = [x for r in records if (x := getattr(r, key)) is not None and r.success == ok]
        return float(np.median(v)) if v else None

    out = _summary([(r.judged, r, r.error) for r in records], near)
    out["near_m"] = near
    out["median_err_m"] = {f"{side}_{'success' if ok else 'failure'}": med(f"{side}_frame_err_m", ok)
                           for side in ("parent", "child") for ok in (True, False)}
    if any(r.before_refinement is not None for r in records):
        # the unrefined outcome with the trial's localisation errors (the same localisations); a
        # trial that failed before any prediction failed both ways
        before = [(r.before_refinement, r, None) if r.before_refinement is not None else
                  (Judgement(), r, r.error or "no unrefined outcome recorded") for r in records]
        out["before_refinement"] = _summary(before, near)
        now, then = [r.success for r in records], [j.success for j, _, _ in before]
        out["gained"] = int(sum(a and not b for a, b in zip(now, then)))
        out["lost"] = int(sum(b and not a for a, b in zip(now, then)))
    return out


def markdown(rows: Sequence[tuple[str, dict]]) -> str:
    def cm_deg(s: Mapping) -> str:
        m, d = s.get("median_relation_err_m"), s.get("median_relation_err_deg")
        return "-" if m is None else f"{100 * m:.2f} cm / {d:.1f} deg"

    def pct(v: float | None) -> str:
        return "-" if v is None else f"{100 * v:.0f}%"

    lines = ["| run | trials | success | fails: penetration / contact / upright / placement / error | localised fails "
             "| median relation error | success, spec's criteria |",
             "|---|---|---|---|---|---|---|"]
    for name, m in rows:
        for label, s in ((name, m), *(((f"{name} (before refinement)", m["before_refinement"]),)
                                      if "before_refinement" in m else ())):
            f = s["failures"]
            lines.append(f"| {label} | {s['n_trials']} | {100 * s['successes'] / max(s['n_trials'], 1):.0f}% | "
                         f"{f['no_penetration']} / {f['contact']} / {f['upright']} / {f['in_place']} / {f['error']} | "
                         f"{s['localised_failures']} | {cm_deg(s)} | {pct(s['spec_success_rate'])} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="evaluation output directories (eval.out_dir)")
    ap.add_argument("--near", type=float, default=0.015, help="metres: a localisation within this is not a miss")
    ap.add_argument("--json", action="store_true", help="print the counts as JSON instead of a table")
    ap.add_argument("--task", default=None, help="with --objects-dir, for a run without metrics.json yet")
    ap.add_argument("--objects-dir", default=None,
                    help="compute relation errors missing from the records (runs recorded before they were)")
    args = ap.parse_args(argv)
    try:
        rows = []
        for d in args.runs:
            records = read_trials(d)
            if args.objects_dir:
                add_relation_errors(records, args.task or task_of(d), args.objects_dir)
            rows.append((str(d), failure_modes(records, args.near)))
    except RndfError as exc:
        raise SystemExit(f"failures: error: {exc}") from None
    print(json.dumps(dict(rows), indent=2) if args.json else markdown(rows))


if __name__ == "__main__":
    main()

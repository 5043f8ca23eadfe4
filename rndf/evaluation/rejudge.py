"""Judge an evaluation's trials again from their records alone, and compare the success rules.

    python -m rndf.evaluation.rejudge metrics/matrix/mug_on_rack/upright/rndf [DIR ...] \
        [--objects-dir data/objects] [--out F.json]

A record (`rndf.evaluation.records.TrialRecord`, versions 2 and 3) holds the instance names, the
judged parent pose and the released child pose: the check runs again on exactly those (and on the
unrefined pose of a refining method), without rebuilding the trial from its seed, and each
criterion, the settled pose and the outcome are compared with the record. The check runs in the
reference scene (`conf/scene/reference.yaml`), the one every committed evaluation used.

Prints per run, as a JSON line: how many trials reproduced every criterion, and the success rate
by three rules on the same trials: `held` (contact, upright, overlap limit and flip test: the
check without the placement criterion), `spec` (the supplementary's criteria: contact, upright,
falls away with the parent turned over) and `success` (all criteria, placement included), with the
trials whose outcome the placement criterion changed. Nothing in the run directory is changed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rndf.config_store import to_plain
from rndf.errors import RndfError
from rndf.evaluation.failures import read_trials
from rndf.evaluation.records import Judgement
from rndf.objects.instance import ObjectInstance
from rndf.objects.splits import reading_test_split
from rndf.tasks import load_task
from rndf.tasks.success import CRITERIA

RULES = ("held", "spec", "success")


def rules(judged: Judgement) -> dict[str, bool]:
    """The three rules' verdicts on one judged pose."""
    return {"held": judged.held, "spec": bool(judged.spec_success), "success": bool(judged.success)}


class _Instances:
    def __init__(self, objects_dir: Path):
        self.dir, self.cache = objects_dir, {}

    def __call__(self, category: str, name: str) -> ObjectInstance:
        if (category, name) not in self.cache:
            path = self.dir / category / f"{name}.json"
            if not path.is_file():
                raise RndfError(f"rejudge: instance {name} is not under {self.dir / category}; pass the run's "
                                "--objects-dir")
            self.cache[category, name] = ObjectInstance.load(path)
        return self.cache[category, name]


def rejudge_run(run_dir: str | Path, objects_dir: str | Path | None = None) -> dict:
    from omegaconf import OmegaConf

    from rndf.provenance import run_provenance
    from rndf.sim import Scene
    from rndf.tasks.success import check_success

    run_dir = Path(run_dir)
    metrics = json.loads((run_dir / "metrics.json").read_text())
    task = load_task(metrics["task"])
    objects_dir = Path(objects_dir or run_provenance(run_dir).get("objects_dir") or "data/objects")
    instance = _Instances(objects_dir)
    scene_cfg = to_plain(OmegaConf.load(Path(__file__).resolve().parents[2] / "conf" / "scene"
                                                      / "reference.yaml"))
    trials = []
    with reading_test_split("rndf.evaluation.rejudge"), Scene(scene_cfg) as scene:
        for r in read_trials(run_dir):
            if r.T_B is None:
                trials.append({"trial": r.trial, "error": r.error, "reproduced": r.error is not None,
                               "recorded": rules(r.judged), "now": rules(Judgement())})
                continue
            parent, child = instance(task.parent, r.parent), instance(task.child, r.child)
            row = {"trial": r.trial}
            for key, recorded in (("", r.judged), ("before_refinement", r.before_refinement)):
                if recorded is None:
                    continue
                now = Judgement.from_result(check_success(
                    scene, parent, child, np.asarray(r.parent_judged_pose, float),
                    np.asarray(recorded.placed_child_pose, float), task.success, relation=task.relation))
                same = all(now.criterion(c) == recorded.criterion(c) for c in ("success", *CRITERIA))
                same &= bool(np.allclose(now.final_child_pose, recorded.final_child_pose, atol=1e-6))
                out = {"reproduced": bool(same), "recorded": rules(recorded), "now": rules(now),
                       "in_place": now.in_place, "placement": now.placement}
                if key:
                    row[key] = out
                else:
                    row.update(out)
            trials.append(row)
    return {"summary": summarise_rules(run_dir, metrics, trials), "trials": trials}


def summarise_rules(run_dir: Path, metrics: dict, trials: list[dict]) -> dict:
    def rate(rows, rule):
        return float(np.mean([row["now"][rule] for row in rows])) if rows else 0.0

    changed = [t["trial"] for t in trials if t["now"]["held"] and not t["now"]["success"]]
    out = {"run": str(run_dir), "task": metrics["task"], "pose": metrics["pose"], "method": metrics.get("method"),
           "n_trials": len(trials), "reproduced": int(sum(t["reproduced"] for t in trials)),
           **{f"{rule}_rate": rate(trials, rule) for rule in RULES},
           "recorded_success_rate": float(np.mean([t["recorded"]["success"] for t in trials])) if trials else 0.0,
           "placement_failed": changed}
    before = [t["before_refinement"] for t in trials if "before_refinement" in t]
    if before:
        out["before_refinement"] = {"n_trials": len(before), "reproduced": int(sum(b["reproduced"] for b in before)),
                                    **{f"{rule}_rate": rate(before, rule) for rule in RULES}}
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path, help="evaluation run directories (metrics.json, trials.jsonl)")
    ap.add_argument("--objects-dir", type=Path, default=None,
                    help="where the run's instances are (default: the run's own, else data/objects)")
    ap.add_argument("--out", type=Path, default=None, help="write every run's per-trial outcomes here (JSON)")
    args = ap.parse_args(argv)
    try:
        results = [rejudge_run(d, args.objects_dir) for d in args.runs]
    except RndfError as exc:
        raise SystemExit(f"rejudge: {exc}") from None
    for res in results:
        print(json.dumps(res["summary"]))
    if args.out:
        from rndf.io import write_json

        write_json(args.out, results)


if __name__ == "__main__":
    main()

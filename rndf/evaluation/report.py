"""The results report: markdown tables generated from the committed metrics, never typed by hand.

    text = results_markdown(Path("metrics"))      # what `python -m pipelines.report` writes

Sections: the evaluation matrix (`metrics/matrix/<task>/<pose>/<method>/metrics.json`: success
with its 95 % Wilson interval, the rule without the placement criterion, the paper's rule), the
same cells at the previous localisation defaults on the same trials
(`metrics/speed/previous_defaults/`), and the seconds per stage of `benchmarks/relation_speed.py`
runs (`metrics/speed/relation_speed_*.json`). The output depends only on those files, so a test
can regenerate it and compare (docs/results.md is stale when they differ).
"""

from __future__ import annotations

import json
from pathlib import Path

TASKS = ("mug_on_rack", "bowl_on_mug", "bottle_in_container")
POSES = ("upright", "arbitrary", "both_arbitrary")
METHODS = ("oracle", "rndf", "rndf_ebm", "patch_match")
METHOD_NAMES = {"oracle": "oracle (true poses)", "rndf": "R-NDF", "rndf_ebm": "R-NDF + EBM",
                "patch_match": "Patch Match"}


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def _trials(run_dir: Path) -> dict[int, bool]:
    path = run_dir / "trials.jsonl"
    if not path.is_file():
        return {}
    return {int(r["trial"]): bool(r["success"]) for r in map(json.loads, path.read_text().splitlines())}


def matrix_section(matrix: Path) -> list[str]:
    lines = ["## Evaluation matrix", "",
             "Test split, seed 123, 100 trials per cell unless the table says otherwise. Success needs "
             "contact, upright, no penetration and in place; *held* leaves out in place (the child held "
             "by the parent anywhere); *paper rule* is the supplementary's (contact, upright, falls away "
             "from the turned-over parent). The interval is the 95 % Wilson score interval.", ""]
    for task in TASKS:
        lines += [f"### {task}", "", "| pose | method | success | 95 % interval | held | paper rule | trials | s / trial |",
                  "|---|---|---|---|---|---|---|---|"]
        for pose in POSES:
            for method in METHODS:
                m = _load(matrix / task / pose / method / "metrics.json")
                if m is None:
                    lines.append(f"| {pose} | {METHOD_NAMES[method]} | not run | | | | | |")
                    continue
                lo, hi = m.get("success_ci95", [None, None])
                ci = "-" if lo is None else f"{100 * lo:.0f}-{100 * hi:.0f} %"
                lines.append(f"| {pose} | {METHOD_NAMES[method]} | {_pct(m['success_rate'])} | {ci} | "
                             f"{_pct(m.get('held_success_rate'))} | {_pct(m.get('spec_success_rate'))} | "
                             f"{m['n_trials']} | {m['seconds_per_trial']:.2f} |")
        lines.append("")
    return lines


def previous_defaults_section(matrix: Path, previous: Path) -> list[str]:
    cells = sorted(p.parent for p in previous.glob("*/*/rndf/metrics.json"))
    if not cells:
        return []
    lines = ["## R-NDF at the previous localisation defaults, on the same trials", "",
             "The previous defaults (`eval/localize=random`, `eval.local_registration.tolerance=1e-5`) "
             "against the current ones, cell by cell on the same test trials (same seed, pairs and poses).", "",
             "| task | pose | previous | current | trials changed (previous -> current) | s / trial previous, current |",
             "|---|---|---|---|---|---|"]
    for cell in cells:
        pose, task = cell.parent.name, cell.parent.parent.name
        old, new = _load(cell / "metrics.json"), _load(matrix / task / pose / "rndf" / "metrics.json")
        if new is None:
            lines.append(f"| {task} | {pose} | {_pct(old['success_rate'])} | not run | | |")
            continue
        a, b = _trials(cell), _trials(matrix / task / pose / "rndf")
        changed = [f"{i} ({'pass' if a[i] else 'fail'} -> {'pass' if b[i] else 'fail'})"
                   for i in sorted(set(a) & set(b)) if a[i] != b[i]]
        lines.append(f"| {task} | {pose} | {_pct(old['success_rate'])} | {_pct(new['success_rate'])} | "
                     f"{', '.join(changed) or 'none'} | {old['seconds_per_trial']:.1f}, {new['seconds_per_trial']:.1f} |")
    return lines + [""]


def speed_section(speed: Path) -> list[str]:
    lines = []
    for path in sorted(speed.glob("relation_speed_*.json")):
        s = json.loads(path.read_text())
        names = list(s["settings"])
        lines += [f"## Seconds per stage: {path.stem}", "",
                  f"`{s['command']}`", "",
                  f"{s['trials']} {s['pose']} trials per task on the {s['split']} split, {s['threads']} torch "
                  f"threads, {s['cpus']} CPUs ({s['machine']}); medians; ratios to {names[0]}, within this run only.", ""]
        for task, runs in s["tasks"].items():
            lines += [f"### {task}", "", "| stage | " + " | ".join(names) + " | " +
                      " | ".join(f"{n} / {names[0]}" for n in names[1:]) + " |",
                      "|---" * (1 + 2 * len(names) - 1) + "|"]
            for stage in runs[names[0]]["median_seconds"]:
                vals = [runs[n]["median_seconds"][stage] for n in names]
                if all(v is None for v in vals):
                    continue
                fmt = ["-" if v is None else f"{v:.3f}" for v in vals]
                ratios = ["-" if v is None or not vals[0] else f"{v / vals[0]:.2f}x" for v in vals[1:]]
                lines.append(f"| {stage} | " + " | ".join(fmt) + " | " + " | ".join(ratios) + " |")
            base = runs[names[0]]["success_by_trial"]
            lines.append("| success | " + " | ".join(_pct(runs[n]["success_rate"]) for n in names) + " | " +
                         " | ".join("differs on " + (", ".join(t for t, ok in runs[n]["success_by_trial"].items()
                                                               if ok != base.get(t)) or "none")
                                    for n in names[1:]) + " |")
            lines.append("")
    return lines


def results_markdown(metrics: Path) -> str:
    """docs/results.md from the metrics under `metrics`."""
    metrics = Path(metrics)
    lines = ["# Results", "",
             "Generated by `python -m pipelines.report` from the files under `metrics/`; do not edit.", ""]
    lines += matrix_section(metrics / "matrix")
    lines += previous_defaults_section(metrics / "matrix", metrics / "speed" / "previous_defaults")
    lines += speed_section(metrics / "speed")
    return "\n".join(lines).rstrip() + "\n"

"""The results report: markdown tables generated from the committed metrics, never typed by hand.

    text = results_markdown(Path("metrics"))      # what `python -m pipelines.report` writes

Sections: the evaluation matrix (`metrics/matrix/<task>/<pose>/<method>/metrics.json`: success
with its 95 % Wilson interval, the rule without the placement criterion, the paper's rule), the
same cells at the previous localisation defaults on the same trials
(`metrics/speed/previous_defaults/`), the seconds per stage of `benchmarks/relation_speed.py`
runs (`metrics/speed/relation_speed_*.json`), the ablation (`metrics/ablation/<task>/ablation.json`)
and the NDFs' keypoint gate (`models/ndf_<category>.eval.json`). The output depends only on those
files, so a test can regenerate it and compare (docs/results.md is stale when they differ); the
plots it links are drawn by `rndf.evaluation.report_plots` from the same files.
"""

from __future__ import annotations

import json
from pathlib import Path

from rndf.evaluation.relational import wilson_interval

TASKS = ("mug_on_rack", "bowl_on_mug", "bottle_in_container")   # the report's order of the tasks it knows


def matrix_tasks(matrix: Path) -> list[str]:
    """The tasks the matrix under `matrix` has results of: TASKS's first, then the others by name."""
    have = sorted(p.name for p in Path(matrix).iterdir() if p.is_dir()) if Path(matrix).is_dir() else []
    return [t for t in TASKS if t in have] + [t for t in have if t not in TASKS]
POSES = ("upright", "arbitrary", "both_arbitrary")
METHODS = ("oracle", "rndf", "rndf_ebm", "patch_match", "pose_regression")
METHOD_NAMES = {"oracle": "oracle (true poses)", "rndf": "R-NDF", "rndf_ebm": "R-NDF + EBM",
                "patch_match": "Patch Match", "pose_regression": "Pose Regression"}


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def _trials(run_dir: Path) -> dict[int, bool]:
    path = run_dir / "trials.jsonl"
    if not path.is_file():
        return {}
    from rndf.evaluation.trial_log import read_records

    return {r.trial: r.success for r in read_records(path)}


def matrix_section(matrix: Path) -> list[str]:
    lines = ["## Evaluation matrix", "",
             "Test split, seed 123, 100 trials per cell unless the table says otherwise. Success needs "
             "contact, upright, no penetration and in place; *held* leaves out in place (the child held "
             "by the parent anywhere); *paper rule* is the supplementary's (contact, upright, falls away "
             "from the turned-over parent). The interval is the 95 % Wilson score interval.", ""]
    for task in matrix_tasks(matrix):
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


# benchmarks/relation_speed.py's stages in the order of the chain (its JSON keeps them sorted)
STAGE_ORDER = ("parent localisation", "child localisation", "registration", "refinement", "clearance",
               "physics check", "inference (all of the above but physics)", "trial")


def _setting_order(s: dict) -> list[str]:
    """The settings in the order the command gave them (`--setting NAME:...`; the JSON sorts them)."""
    import re

    given = re.findall(r"--setting\s+['\"]?([^:'\"\s]+):", s.get("command", ""))
    return [n for n in given if n in s["settings"]] + [n for n in s["settings"] if n not in given]


def speed_section(speed: Path) -> list[str]:
    lines = []
    for path in sorted(speed.glob("relation_speed_*.json")):
        s = json.loads(path.read_text())
        names = _setting_order(s)
        lines += [f"## Seconds per stage: {path.stem}", "",
                  f"`{s['command']}`", "",
                  f"{s['trials']} {s['pose']} trials per task on the {s['split']} split, {s['threads']} torch "
                  f"threads, {s['cpus']} CPUs ({s['machine']}); medians; ratios to {names[0]}, within this run only.", ""]
        for task, runs in s["tasks"].items():
            lines += [f"### {task}", "", "| stage | " + " | ".join(names) + " | " +
                      " | ".join(f"{n} / {names[0]}" for n in names[1:]) + " |",
                      "|---" * (1 + 2 * len(names) - 1) + "|"]
            stages = runs[names[0]]["median_seconds"]
            for stage in sorted(stages, key=lambda k: STAGE_ORDER.index(k) if k in STAGE_ORDER else len(STAGE_ORDER)):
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


def _interval(rate: float, n: int) -> str:
    lo, hi = wilson_interval(round(rate * n), n)
    return f"{100 * lo:.0f}-{100 * hi:.0f} %"


def _object_manifests(run_dir: Path) -> dict[str, str]:
    from rndf.provenance import run_provenance

    metrics = _load(run_dir / "metrics.json") or {}
    inputs = (run_provenance(run_dir) or metrics.get("provenance") or {}).get("inputs", {})
    return {k: v for k, v in inputs.items() if k.startswith("data/objects/")}


def ablation_section(ablation: Path, matrix: Path) -> list[str]:
    files = sorted(ablation.glob("*/ablation.json"))
    if not files:
        return []
    lines = ["## Ablation (the paper's Fig. 5a)", "",
             "One demo; ten demos with their query frames left where keypoint alignment puts them; ten "
             "demos aligned in rounds (the release targets); the last with the EBM refinement after it. "
             "`python -m pipelines.ablation task=<task>`. *Objects* says whether a run's object manifests "
             "are those of the matrix's oracle cells (*current*) or an earlier object set (rerun it).", ""]
    for path in files:
        a = json.loads(path.read_text())
        runs = path.parent / "runs"
        current = [_object_manifests(p.parent) for p in sorted(matrix.glob(f"{a['task']}/*/oracle/metrics.json"))]
        lines += [f"### {a['task']}", "", "| variant | pose | success | 95 % interval | split | objects | trials | s / trial |",
                  "|---|---|---|---|---|---|---|---|"]
        for variant, poses in a["variants"].items():
            for pose, r in poses.items():
                run = _load(runs / f"{variant}_{pose}" / "metrics.json") or {}
                mine = _object_manifests(runs / f"{variant}_{pose}")
                objects = "not recorded" if not mine else "current" if mine in current else "earlier set"
                lines.append(f"| {variant} | {pose} | {_pct(r['success_rate'])} | "
                             f"{_interval(r['success_rate'], r['n_trials'])} | {run.get('split', 'not recorded')} | "
                             f"{objects} | {r['n_trials']} | {r['seconds_per_trial']:.2f} |")
        lines.append("")
    return lines


def gate_section(models: Path) -> list[str]:
    files = sorted(models.glob("ndf_*.eval.json"))
    if not files:
        return []
    lines = ["## NDF keypoint gate", "",
             "Keypoint transfer between unseen validation instances: a query set at a semantic frame of "
             "instance A (upright) is localised on instance B (random SO(3) pose, observed as a rendered "
             "cloud); the error is the distance of the transferred frame from B's true frame. "
             "`python -m pipelines.eval_ndf category=<c>`; reconstruction on held-out shapes beside it.", "",
             "| category | frame | pairs | median | p90 | within 2.5 cm | IoU | SDF error near surface | checkpoint |",
             "|---|---|---|---|---|---|---|---|---|"]
    for path in files:
        e = json.loads(path.read_text())
        rec = e.get("reconstruction", {})
        for f in e["frames"]:
            lines.append(f"| {e['category']} | {f['frame']} | {f['n_pairs']} | {100 * f['median_m']:.2f} cm | "
                         f"{100 * f['p90_m']:.2f} cm | {_pct(f['within_2.5cm'])} | "
                         f"{rec.get('iou', float('nan')):.2f} | {1000 * rec.get('near_surface_abs_err_m', float('nan')):.1f} mm | "
                         f"`{e['checkpoint_sha256'][:12]}` |")
    return lines + [""]


def plots_section(metrics: Path) -> list[str]:
    from rndf.evaluation.report_plots import plot_sources

    return ["## Plots", ""] + [f"![{name}](img/{name})" for name in plot_sources(metrics)] + [""]


def results_markdown(metrics: Path, models: Path | None = None) -> str:
    """docs/results.md from the metrics under `metrics` and the NDF evaluations under `models`
    (default: `metrics`' sibling `models/`)."""
    metrics = Path(metrics)
    models = metrics.parent / "models" if models is None else Path(models)
    lines = ["# Results", "",
             "Generated by `python -m pipelines.report` from the files under `metrics/` and the NDF "
             "evaluations `models/ndf_<category>.eval.json`; do not edit.", ""]
    lines += matrix_section(metrics / "matrix")
    lines += previous_defaults_section(metrics / "matrix", metrics / "speed" / "previous_defaults")
    lines += speed_section(metrics / "speed")
    lines += ablation_section(metrics / "ablation", metrics / "matrix")
    lines += gate_section(models)
    lines += plots_section(metrics)
    return "\n".join(lines).rstrip() + "\n"

"""Per-cell and per-pair outcomes of `scripts/real_meshes.sh` runs, side by side.

    python benchmarks/real_mesh_table.py before=metrics/real_meshes/dev hypotheses=outputs/real_meshes/hyp \
        [--imported data/imported] [--out metrics/real_meshes/dev_table.md]

Each NAME=ROOT holds <task>/<pose>/<method>/trials.jsonl. Instances are named by the mesh file
they were imported from (the import cache's `<name>.json`, `params.source_file`); the rack, which
stays procedural, keeps its instance name.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rndf.evaluation.trial_log import read_records  # noqa: E402


def source_names(imported: Path) -> dict[tuple[str, str], str]:
    """(category, instance name) -> the stem of the mesh file it was imported from."""
    out = {}
    for meta_path in sorted(imported.glob("*/*/*.json")):
        if meta_path.name == "manifest.json":
            continue
        meta = json.loads(meta_path.read_text())
        src = meta.get("params", {}).get("source_file")
        if src:
            out[(meta["category"], meta_path.stem)] = Path(src).stem
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="NAME=ROOT")
    ap.add_argument("--imported", type=Path, default=Path("data/imported"))
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    roots = dict(r.split("=", 1) for r in args.runs)
    names = source_names(args.imported)
    cells = sorted({p.parent.relative_to(root).as_posix() for root in map(Path, roots.values())
                    for p in Path(root).glob("*/*/*/trials.jsonl")})
    lines = ["| task | pose | method | " + " | ".join(roots) + " |", "|---|---|---|" + "---|" * len(roots)]
    pairs: dict[tuple, dict[str, list[int]]] = defaultdict(lambda: defaultdict(lambda: [0, 0]))
    for cell in cells:
        task, pose, method = cell.split("/")
        row = []
        for label, root in roots.items():
            path = Path(root) / cell / "trials.jsonl"
            if not path.is_file():
                row.append("-")
                continue
            records = read_records(path)
            row.append(f"{sum(r.success for r in records)}/{len(records)}")
            for r in records:
                parent_cat, child_cat = _categories(task)
                key = (task, pose, names.get((parent_cat, r.parent), r.parent), names.get((child_cat, r.child), r.child))
                pairs[key][label][0] += int(r.success)
                pairs[key][label][1] += 1
        lines.append(f"| {task} | {pose} | {method} | " + " | ".join(row) + " |")
    lines += ["", "| task | pose | parent | child | " + " | ".join(roots) + " |", "|---|---|---|---|" + "---|" * len(roots)]
    for key in sorted(pairs):
        cols = [f"{pairs[key][label][0]}/{pairs[key][label][1]}" if label in pairs[key] else "-" for label in roots]
        lines.append("| " + " | ".join(key) + " | " + " | ".join(cols) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)


def _categories(task: str) -> tuple[str, str]:
    from rndf.tasks import load_task

    spec = load_task(task)
    return spec.parent, spec.child


if __name__ == "__main__":
    main()

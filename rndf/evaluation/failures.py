"""Why the trials of an evaluation failed: failure modes per criterion, and whether it was a
localisation that missed or a relative pose that was close and still did not hold.

    python -m rndf.evaluation.failures metrics/evaluate/mug_on_rack/rndf_ebm_upright [DIR ...] [--near 0.015]

Reads each directory's `trials.jsonl` (or the `trials.partial.jsonl` of a run still going).
Modes are exclusive, in the check's order: `error` (no prediction), `no_penetration` (the
released child overlaps or interlocks with the parent), `contact` (it did not end on the parent),
`upright` (it ended tilted). A failure is `localised` when both query origins were within `near`
of their true frames (`parent_frame_err_m`, `child_frame_err_m`): the remaining error is in the
relative pose itself, not in finding the parts. For a refining method (`before_refinement` in the
records) the same is counted for the unrefined prediction, with the trials gained and lost.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from rndf.errors import RndfError

MODES = ("error", "no_penetration", "contact", "upright")


def failure_mode(record: Mapping) -> str | None:
    """The first criterion a trial failed, in the check's order; None for a success."""
    if record.get("success"):
        return None
    if "error" in record:
        return "error"
    for c in ("no_penetration", "contact", "upright"):
        if not record.get(c):
            return c
    return "error"   # judged failed without a failed criterion: count it, do not hide it


def read_trials(run_dir: str | Path) -> list[dict]:
    d = Path(run_dir)
    path = d / "trials.jsonl"
    partial = d / "trials.partial.jsonl"
    if not path.is_file() and partial.is_file():
        lines = partial.read_text().splitlines()[1:]   # the first line is the resume header
    elif path.is_file():
        lines = path.read_text().splitlines()
    else:
        raise RndfError(f"{d}: no trials.jsonl or trials.partial.jsonl; run pipelines.evaluate with eval.out_dir={d}")
    records = []
    for line in lines:
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:   # a run killed while writing its last line
            continue
    return records


def failure_modes(records: Sequence[Mapping], near: float = 0.015) -> dict:
    """Counts per mode, localised failures, and median frame errors of successes and failures."""
    def summary(outcomes: Sequence[Mapping]) -> dict:
        modes = [failure_mode(r) for r in outcomes]
        fails = [(r, m) for r, m in zip(outcomes, modes) if m is not None]
        errs = [(r.get("parent_frame_err_m"), r.get("child_frame_err_m")) for r, _ in fails]
        localised = sum(p is not None and c is not None and p <= near and c <= near for p, c in errs)
        return {"n_trials": len(outcomes), "successes": sum(m is None for m in modes),
                "failures": {m: sum(x == m for x in modes) for m in MODES},
                "localised_failures": int(localised)}

    def med(key: str, ok: bool) -> float | None:
        v = [r[key] for r in records if key in r and bool(r.get("success")) == ok]
        return float(np.median(v)) if v else None

    out = summary(records)
    out["near_m"] = near
    out["median_err_m"] = {f"{side}_{'success' if ok else 'failure'}": med(f"{side}_frame_err_m", ok)
                           for side in ("parent", "child") for ok in (True, False)}
    if all("before_refinement" in r for r in records) and records:
        before = [{**r, **r["before_refinement"]} for r in records]
        out["before_refinement"] = summary(before)
        now = [bool(r.get("success")) for r in records]
        then = [bool(r["before_refinement"].get("success")) for r in records]
        out["gained"] = int(sum(a and not b for a, b in zip(now, then)))
        out["lost"] = int(sum(b and not a for a, b in zip(now, then)))
    return out


def markdown(rows: Sequence[tuple[str, dict]]) -> str:
    lines = ["| run | trials | success | fails: penetration / contact / upright / error | localised fails |",
             "|---|---|---|---|---|"]
    for name, m in rows:
        for label, s in ((name, m), *(((f"{name} (before refinement)", m["before_refinement"]),)
                                      if "before_refinement" in m else ())):
            f = s["failures"]
            lines.append(f"| {label} | {s['n_trials']} | {100 * s['successes'] / max(s['n_trials'], 1):.0f}% | "
                         f"{f['no_penetration']} / {f['contact']} / {f['upright']} / {f['error']} | "
                         f"{s['localised_failures']} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="evaluation output directories (eval.out_dir)")
    ap.add_argument("--near", type=float, default=0.015, help="metres: a localisation within this is not a miss")
    ap.add_argument("--json", action="store_true", help="print the counts as JSON instead of a table")
    args = ap.parse_args(argv)
    try:
        rows = [(str(d), failure_modes(read_trials(d), args.near)) for d in args.runs]
    except RndfError as exc:
        raise SystemExit(f"failures: error: {exc}") from None
    print(json.dumps(dict(rows), indent=2) if args.json else markdown(rows))


if __name__ == "__main__":
    main()

"""A training run's curves as one CSV beside its release file: Lightning's CSV logs merged.

A run that resumed has one `logs/version_<k>/metrics.csv` per part, each with rows of its own
kinds (the learning rate, training and validation metrics logged at different steps). The
merged curve has one row per step with every value logged at that step, the later part's where
two logged the same key, and is what `dvc plots show` draws (dvc.yaml `plots`).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from rndf.errors import RndfError
from rndf.io import write_text


def merged_curve(log_dir: str | Path) -> tuple[list[str], list[dict]]:
    """(columns, rows by step) of every `version_<k>/metrics.csv` under `log_dir`, in version order."""
    files = sorted(Path(log_dir).glob("version_*/metrics.csv"), key=lambda p: int(p.parent.name.split("_")[1]))
    if not files:
        raise RndfError(f"{log_dir}: no Lightning CSV logs (version_*/metrics.csv)")
    by_step: dict[int, dict] = {}
    columns: list[str] = ["step"]
    for path in files:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                step = int(row["step"])
                for key, value in row.items():
                    if key in ("step", "epoch") or value in ("", None):
                        continue
                    if key not in columns:
                        columns.append(key)
                    by_step.setdefault(step, {"step": step})[key] = value
    return columns, [by_step[s] for s in sorted(by_step)]


def write_curve(log_dir: str | Path, out_csv: str | Path) -> Path:
    """The merged curve of `log_dir` written to `out_csv` (columns: step, then as first logged)."""
    columns, rows = merged_curve(log_dir)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text(out_csv, buf.getvalue())
    return Path(out_csv)

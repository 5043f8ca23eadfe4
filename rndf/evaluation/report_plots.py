"""The report's PNG plots, drawn from the same committed metrics as its tables.

    paths = write_plots(Path("metrics"), Path("docs/img"))   # what `python -m pipelines.report` writes

Each PNG carries the SHA-256 of the data it was drawn from in its `Source` text chunk, so a test can
tell a stale plot from a current one without comparing pixels (which depend on the font renderer).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from rndf.evaluation.report import METHOD_NAMES, METHODS, POSES, _load, matrix_tasks

SOURCE_KEY = "Source"


def _digest(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def matrix_data(matrix: Path, task: str) -> dict:
    """Per pose and method: [success, interval low, interval high], or None when not run."""
    out = {}
    for pose in POSES:
        for method in METHODS:
            m = _load(matrix / task / pose / method / "metrics.json")
            lo, hi = (m or {}).get("success_ci95", [None, None])
            out[f"{pose}/{method}"] = None if m is None else [m["success_rate"], lo, hi]
    return out


def speed_data(path: Path) -> dict:
    """Per task, setting and stage: the median seconds of a relation_speed run."""
    s = json.loads(path.read_text())
    return {task: {name: {k: v for k, v in run["median_seconds"].items() if v is not None}
                   for name, run in runs.items()} for task, runs in s["tasks"].items()}


def _save(fig, path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, metadata={SOURCE_KEY: _digest(data), "Software": None})
    return path


def _matrix_plot(task: str, data: dict, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    width = 0.8 / len(METHODS)
    x = np.arange(len(POSES))
    for i, method in enumerate(METHODS):
        vals = [data[f"{pose}/{method}"] for pose in POSES]
        ys = [100 * v[0] if v else 0.0 for v in vals]
        err = np.array([[100 * (v[0] - v[1]), 100 * (v[2] - v[0])] if v and v[1] is not None else [0.0, 0.0]
                        for v in vals]).T.clip(min=0.0)    # an interval's end at 0 or 1 can round past the rate
        ax.bar(x + (i - (len(METHODS) - 1) / 2) * width, ys, width, yerr=err, capsize=2, label=METHOD_NAMES[method])
    ax.set_xticks(x, POSES)
    ax.set_ylim(0, 105)
    ax.set_ylabel("success (%)")
    ax.set_title(f"{task}: success with 95 % intervals (missing bar: not run)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    out = _save(fig, path, data)
    plt.close(fig)
    return out


def _speed_plot(name: str, data: dict, path: Path) -> Path:
    import matplotlib.pyplot as plt

    tasks = list(data)
    fig, axes = plt.subplots(1, len(tasks), figsize=(4 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        settings = list(data[task])
        stages = [k for k in data[task][settings[0]] if k != "trial"]
        height = 0.8 / len(settings)
        y = np.arange(len(stages))
        for i, setting in enumerate(settings):
            ax.barh(y + i * height, [data[task][setting].get(k, 0.0) for k in stages], height, label=setting)
        ax.set_yticks(y + height * (len(settings) - 1) / 2, stages, fontsize=7)
        ax.invert_yaxis()
        ax.set_xscale("log")
        ax.set_xlabel("median seconds")
        ax.set_title(task, fontsize=9)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"seconds per stage: {name}", fontsize=9)
    fig.tight_layout()
    out = _save(fig, path, data)
    plt.close(fig)
    return out


def plot_sources(metrics: Path) -> dict[str, object]:
    """Each plot's file name and the data it is drawn from."""
    metrics = Path(metrics)
    out: dict[str, object] = {f"matrix_{t}.png": matrix_data(metrics / "matrix", t)
                              for t in matrix_tasks(metrics / "matrix")}
    for path in sorted((metrics / "speed").glob("relation_speed_*.json")):
        out[f"speed_{path.stem.removeprefix('relation_speed_')}.png"] = speed_data(path)
    return out


def write_plots(metrics: Path, out_dir: Path) -> list[Path]:
    """Every plot of the report under `out_dir`; PNGs there that no metrics give are removed."""
    import matplotlib

    matplotlib.use("Agg")
    out_dir = Path(out_dir)
    sources = plot_sources(metrics)
    for stale in out_dir.glob("*.png"):
        if stale.name not in sources:
            stale.unlink()
    written = []
    for name, data in sources.items():
        if name.startswith("matrix_"):
            written.append(_matrix_plot(name.removeprefix("matrix_").removesuffix(".png"), data, out_dir / name))
        else:
            written.append(_speed_plot(name.removeprefix("speed_").removesuffix(".png"), data, out_dir / name))
    return written


def plot_source_digest(png: Path) -> str | None:
    """The data digest a report PNG was drawn from (None when it carries none)."""
    from PIL import Image

    with Image.open(png) as im:
        return im.text.get(SOURCE_KEY) if hasattr(im, "text") else None


def stale_plots(metrics: Path, out_dir: Path) -> list[str]:
    """The plot names under `out_dir` that are missing, extra or drawn from other data."""
    sources = plot_sources(metrics)
    have = {p.name for p in Path(out_dir).glob("*.png")}
    bad = sorted(have - set(sources)) + sorted(set(sources) - have)
    bad += [n for n in sorted(set(sources) & have) if plot_source_digest(Path(out_dir) / n) != _digest(sources[n])]
    return bad


def dvc_plot_tables(metrics: Path, models: Path) -> dict[str, str]:
    """The CSV files behind dvc.yaml's plots (`dvc plots show`), file name -> text: success with its
    95 % interval per task/pose/method cell and per ablation variant (percent), and the keypoint
    gate's errors per NDF frame (cm)."""
    from rndf.evaluation.relational import wilson_interval

    metrics, models = Path(metrics), Path(models)
    rows = ["cell,success,lo,hi"]
    for task in matrix_tasks(metrics / "matrix"):
        for cell, v in matrix_data(metrics / "matrix", task).items():
            if v is not None and v[1] is not None:
                rows.append(f"{task}/{cell},{100 * v[0]:.1f},{100 * v[1]:.1f},{100 * v[2]:.1f}")
    ablation = ["cell,success,lo,hi"]
    for path in sorted((metrics / "ablation").glob("*/ablation.json")):
        a = json.loads(path.read_text())
        for variant, poses in a["variants"].items():
            for pose, r in poses.items():
                lo, hi = wilson_interval(round(r["success_rate"] * r["n_trials"]), r["n_trials"])
                ablation.append(f"{a['task']}/{pose}/{variant},{100 * r['success_rate']:.1f},{100 * lo:.1f},{100 * hi:.1f}")
    gate = ["frame,median_cm,p90_cm"]
    for path in sorted(models.glob("ndf_*.eval.json")):
        e = json.loads(path.read_text())
        for f in e["frames"]:
            gate.append(f"{e['category']}/{f['frame']},{100 * f['median_m']:.2f},{100 * f['p90_m']:.2f}")
    return {name: "\n".join(lines) + "\n" for name, lines in
            (("success.csv", rows), ("ablation.csv", ablation), ("keypoint_gate.csv", gate))}

"""Descriptor quality against training time: keypoint transfer of every release snapshot.

    python benchmarks/ndf_quality_curve.py --run-dir outputs/train_ndf/mug [--pairs 10]

Evaluates each `snapshots/ndf_step*.ckpt` written during training (and the release file, with
`--release models/ndf_mug.ckpt`) on the category's unseen test instances with the gate's
protocol (`rndf.evaluation.keypoints`), and prints a markdown table: step, training minutes,
validation IoU at that step (from the CSV log), and per frame the median transfer error and the
share of pairs within 2.5 cm. Every row uses the same pairs (same seed).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import torch
from omegaconf import OmegaConf

from rndf.evaluation.keypoints import GATE_FRAMES, TransferConfig, transfer_errors
from rndf.models import load_ndf
from rndf.objects.instance import list_instances

ROOT = Path(__file__).resolve().parents[1]


def val_iou_by_step(run_dir: Path) -> dict[int, float]:
    out = {}
    for log in sorted(run_dir.glob("logs/version_*/metrics.csv")):
        for row in csv.DictReader(open(log)):
            if row.get("val/iou"):
                out[int(row["step"])] = float(row["val/iou"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--run-dir", type=Path, required=True)
    ap.add_argument("--release", type=Path, default=None)
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--iters", type=int, default=150)
    ap.add_argument("--points", type=int, default=1000, help="points of each observed cloud")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--canonical-weight", type=float, default=None,
                    help="evaluate with model.canonical_descriptor_weight set to this (needs a canonical head)")
    ap.add_argument("--steps", default=None, help="comma-separated snapshot steps to evaluate (default: all)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    paths = sorted((args.run_dir / "snapshots").glob("ndf_step*.ckpt"))
    if args.steps:
        wanted = {int(v) for v in args.steps.split(",")}
        paths = [p for p in paths if int(p.stem.removeprefix("ndf_step")) in wanted]
    if args.release is not None:
        paths.append(args.release)
    if not paths:
        raise SystemExit(f"no snapshots under {args.run_dir / 'snapshots'}; train with "
                         "profile.train_ndf.snapshot_every > 0")
    scene = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    ious = val_iou_by_step(args.run_dir)
    cfg = TransferConfig(n_pairs=args.pairs, n_iters=args.iters, n_points=args.points)
    rows = []
    for path in paths:
        ndf = load_ndf(path)
        if args.canonical_weight is not None:
            ndf.cfg.canonical_descriptor_weight = args.canonical_weight
        instances = list_instances(args.objects_dir / ndf.category, "test")
        m = ndf.metadata["metrics"]
        step = int(m.get("step", m.get("steps", -1)))
        iou = ious.get(step - 1, ious.get(step, float("nan")))
        results = [transfer_errors(ndf, instances, f, scene, cfg) for f in GATE_FRAMES[ndf.category]]
        cells = " | ".join(f"{100 * r['median_m']:.2f} cm, {r['within_2.5cm']:.0%}" for r in results)
        rows.append(f"| {path.name} | {step} | {m.get('train_minutes', float('nan')):.1f} | {iou:.3f} | {cells} |")
        print(rows[-1], flush=True)
    frames = GATE_FRAMES[ndf.category]
    print(f"\n{args.pairs} pairs per frame, {args.iters} iterations, {args.points} points per cloud, "
          f"test instances of {ndf.category}\n")
    print("| checkpoint | step | train min | val IoU | " + " | ".join(f"{f}: median, within 2.5 cm" for f in frames) + " |")
    print("|---|---|---|---|" + "---|" * len(frames))
    print("\n".join(rows))



if __name__ == "__main__":
    main()

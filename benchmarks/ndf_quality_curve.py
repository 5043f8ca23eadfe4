"""Descriptor quality against training time: keypoint transfer of every release snapshot.

    python benchmarks/ndf_quality_curve.py --run-dir outputs/train_ndf/mug [--pairs 10]

Evaluates each `snapshots/ndf_step*.ckpt` written during training (and the release file, with
`--release models/ndf_mug.ckpt`) on the category's unseen test instances with the gate's
protocol (`rndf.evaluation.keypoints`), and prints a markdown table: step, training minutes,
validation IoU (the checkpoint's own where it records one, as a release does; else the run's last
validation at or before that step, from the CSV log), and per frame the median transfer error and
the share of pairs within 2.5 cm. Every row uses the same pairs (same seed).

`--csv curve.csv` also writes the rows as a plottable file (`dvc plots show curve.csv -x
train_minutes -y median_m`), one row per checkpoint and frame. Rows already in it for the
same checkpoint file content and protocol (pairs, iterations, points) are kept and not evaluated
again, so a curve can grow over several runs (a snapshot written later adds its row).

`--gate-json models/ndf_mug.eval.json` (repeatable) takes a checkpoint's figures from a
`pipelines.eval_ndf` output of the same checkpoint file and protocol instead of evaluating it: the
gate draws its pairs one after another from its seed, so the first 20 of a 50-pair gate are the
20 pairs of this benchmark.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
from pathlib import Path

import torch
from omegaconf import OmegaConf

from rndf.evaluation.keypoints import GATE_FRAMES, TransferConfig, transfer_errors, transfer_summary
from rndf.io import atomic_path, sha256_file
from rndf.models import load_ndf
from rndf.models.checkpoint import training_totals
from rndf.objects.instance import list_instances

ROOT = Path(__file__).resolve().parents[1]


def val_iou_by_step(run_dir: Path) -> dict[int, float]:
    out = {}
    for log in sorted(run_dir.glob("logs/version_*/metrics.csv")):
        for row in csv.DictReader(open(log)):
            if row.get("val/iou"):
                out[int(row["step"])] = float(row["val/iou"])
    return out


CURVE_FIELDS = ("checkpoint", "checkpoint_sha256", "step", "train_minutes", "val_iou", "frame", "pairs", "iters",
                "points", "median_m", "p90_m", "within_2.5cm")


def read_curve(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and set(rows[0]) != set(CURVE_FIELDS):
        raise SystemExit(f"{path}: not a curve file of this benchmark (columns {sorted(rows[0])}); "
                         "give another --csv path")
    return rows


def write_curve(path: Path, rows: list[dict]) -> None:
    # stable: a checkpoint's frames stay in the order written (GATE_FRAMES)
    rows = sorted(rows, key=lambda r: (float(r["train_minutes"]), r["checkpoint"]))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CURVE_FIELDS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())


def results_from_gate(gate_jsons: list[Path], digest: str, frames: list[str],
                      cfg: TransferConfig) -> list[dict] | None:
    """The per-frame results of `cfg` from an eval_ndf output of the checkpoint with this digest, if one
    ran the same protocol on at least `cfg.n_pairs` pairs (its first n_pairs are this run's pairs)."""
    want = {k: v for k, v in dataclasses.asdict(cfg).items() if k not in ("n_pairs", "diagnose")}
    # a gate file written before a TransferConfig field existed ran with that field's default
    default = {f.name: f.default for f in dataclasses.fields(TransferConfig)}
    for path in gate_jsons:
        try:
            gate = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise SystemExit(f"--gate-json {path}: cannot be read ({exc})") from None
        if gate.get("checkpoint_sha256") != digest:
            continue
        found = {r["frame"]: r for r in gate.get("frames", [])}
        recorded = gate.get("gate", {})
        if (any(recorded.get(k, default[k]) != v for k, v in want.items()) or set(found) != set(frames)
                or any(len(found[f]["errors_m"]) < cfg.n_pairs for f in frames)):
            print(f"--gate-json {path}: same checkpoint, another protocol or fewer pairs; evaluating instead")
            continue
        return [transfer_summary(f, found[f]["errors_m"][: cfg.n_pairs]) for f in frames]
    return None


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
    ap.add_argument("--part-weight", type=float, default=None,
                    help="evaluate with model.part_descriptor_weight set to this (needs a part head; 0: off)")
    ap.add_argument("--steps", default=None, help="comma-separated snapshot steps to evaluate (default: all)")
    ap.add_argument("--csv", type=Path, default=None, help="also write (and extend) the curve as this CSV file")
    ap.add_argument("--gate-json", type=Path, action="append", default=[],
                    help="an eval_ndf output whose first --pairs pairs stand for its checkpoint (repeatable)")
    args = ap.parse_args()
    # a changed descriptor weight changes the descriptors of the same file: never a curve's or gate's figures then
    reweighted = args.canonical_weight is not None or args.part_weight is not None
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
    category = load_ndf(paths[0]).category
    frames = GATE_FRAMES[category]

    def row(name, step, minutes, iou, medians, withins) -> str:
        cells = " | ".join(f"{100 * md:.2f} cm, {w:.0%}" for md, w in zip(medians, withins))
        return f"| {name} | {step} | {minutes:.1f} | {iou:.3f} | {cells} |"

    rows, reused, from_gate = [], 0, 0
    curve = read_curve(args.csv) if args.csv and not reweighted else None
    protocol = {"pairs": str(args.pairs), "iters": str(args.iters), "points": str(args.points)}
    for path in paths:
        digest = sha256_file(path) if curve is not None or args.gate_json else None
        done = {r["frame"]: r for r in curve or () if r["checkpoint_sha256"] == digest
                and all(r[k] == v for k, v in protocol.items())}
        if set(done) == set(frames):
            first = done[frames[0]]
            rows.append(row(path.name, first["step"], float(first["train_minutes"]), float(first["val_iou"]),
                            [float(done[f]["median_m"]) for f in frames],
                            [float(done[f]["within_2.5cm"]) for f in frames]))
            reused += 1
            print(rows[-1], flush=True)
            continue
        ndf = load_ndf(path)
        if args.canonical_weight is not None:
            ndf.cfg.canonical_descriptor_weight = args.canonical_weight
        if args.part_weight is not None:
            if not ndf.cfg.part_head:
                raise SystemExit(f"--part-weight: {path} has no part head (model.part_head=0)")
            ndf.cfg.part_descriptor_weight = args.part_weight
        m = ndf.metadata["metrics"]
        run_step = int(m.get("step", m.get("steps", -1)))
        step, minutes = training_totals(ndf.metadata)   # a fine-tuned file counts its start's too
        # a snapshot records no validation: the run's last one at or before its step
        earlier = [k for k in ious if k <= run_step]
        iou = float(m.get("val/iou", ious[max(earlier)] if earlier else float("nan")))
        results = (results_from_gate(args.gate_json, digest, frames, cfg)
                   if args.gate_json and not reweighted else None)
        if results is None:
            instances = list_instances(args.objects_dir / ndf.category, "val")
            results = [transfer_errors(ndf, instances, f, scene, cfg) for f in frames]
        else:
            from_gate += 1
        if curve is not None:
            # read again: another run may have added rows meanwhile
            curve = [r for r in read_curve(args.csv) if r["checkpoint_sha256"] != digest
                     or any(r[k] != v for k, v in protocol.items())]
            curve += [{"checkpoint": str(path), "checkpoint_sha256": digest, "step": step,
                       "train_minutes": f"{minutes:.2f}", "val_iou": f"{iou:.4f}",
                       "frame": r["frame"], **protocol, "median_m": f"{r['median_m']:.5f}",
                       "p90_m": f"{r['p90_m']:.5f}", "within_2.5cm": f"{r['within_2.5cm']:.3f}"} for r in results]
            write_curve(args.csv, curve)
        rows.append(row(path.name, step, minutes, iou, [r["median_m"] for r in results],
                        [r["within_2.5cm"] for r in results]))
        print(rows[-1], flush=True)
    if reused:
        print(f"\n{reused} of {len(paths)} checkpoints taken from {args.csv} (evaluated before with this protocol)")
    if from_gate:
        print(f"{from_gate} of {len(paths)} checkpoints' figures taken from the first {args.pairs} pairs of "
              "their --gate-json")
    print(f"\n{args.pairs} pairs per frame, {args.iters} iterations, {args.points} points per cloud, "
          f"test instances of {category}\n")
    print("| checkpoint | step | train min | val IoU | " + " | ".join(f"{f}: median, within 2.5 cm" for f in frames) + " |")
    print("|---|---|---|---|" + "---|" * len(frames))
    print("\n".join(rows))


if __name__ == "__main__":
    main()

"""The keypoint-transfer error a descriptor made only of canonical box coordinates would have.

    python benchmarks/canonical_floor.py [--objects-dir data/objects] [--split test] [--symmetry container=box_long]

The default NDF appends its canonical-coordinate head (the query's position relative to the
instance's bounding-box centre, in half extents; `rndf.data.ndf_dataset.canonical_targets`) to
the descriptor with weight 30, so localisation is pulled to the point of B whose box coordinates
equal those of A's semantic point. Where the part sits at another relative place on B (a mug
handle higher up the body), that point is not B's semantic point. This prints, per gate frame, the
distance between the two over every ordered pair of instances of the split: the error a perfect
canonical head alone would make, which the geometric part of the descriptor has to beat. For
`axial` categories the coordinates are (radius, height), for `box` (|x|, |y|, z): the point of B
taken is the nearest one with A's coordinates, so these floors are lower bounds.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from rndf.data.ndf_dataset import SYMMETRIES, canonical_box, canonical_targets, geometric_axes
from rndf.evaluation.keypoints import GATE_FRAMES
from rndf.objects.instance import list_instances

ROOT = Path(__file__).resolve().parents[1]


def floor_error(a, b, frame: str, symmetry: str) -> np.ndarray:
    """(3,) offset from B's semantic point to the nearest point of B with the canonical
    coordinates of A's semantic point (metres, B's frame)."""
    (ca, ha), (cb, hb) = canonical_box(a.meta), canonical_box(b.meta)
    oa, ob = geometric_axes(ha, symmetry), geometric_axes(hb, symmetry)   # box_long: x the longer side
    coord = canonical_targets(((a.frame(frame)[0] - ca) / ha)[oa], symmetry)
    truth = b.frame(frame)[0]
    rel = ((truth - cb) / hb)[ob]
    if symmetry == "none":
        point = coord
    elif symmetry == "axial":       # the circle of radius coord[0] at height coord[1], nearest the truth
        r = np.hypot(*rel[:2])
        heading = rel[:2] / r if r > 1e-9 else np.array([1.0, 0.0])
        point = np.array([*(coord[0] * heading), coord[1]])
    else:                           # box: the mirror image nearest the truth
        point = np.array([np.copysign(coord[0], rel[0]), np.copysign(coord[1], rel[1]), coord[2]])
    unordered = np.empty(3)
    unordered[ob] = point
    return unordered * hb + cb - truth


def category_symmetry(text: str) -> tuple[str, str]:
    """argparse type of `--symmetry CATEGORY=SYMMETRY`."""
    category, sep, symmetry = text.partition("=")
    if not sep or category not in GATE_FRAMES or symmetry not in SYMMETRIES:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected CATEGORY=SYMMETRY with CATEGORY one of {tuple(GATE_FRAMES)} "
            f"and SYMMETRY one of {SYMMETRIES}")
    return category, symmetry


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--split", default="val")
    ap.add_argument("--symmetry", action="append", default=[], type=category_symmetry, metavar="CATEGORY=SYMMETRY",
                    help="override conf/category/<c>.yaml canonical_symmetry, e.g. container=box_long")
    args = ap.parse_args()
    symmetry = {c: str(OmegaConf.load(ROOT / "conf" / "category" / f"{c}.yaml").canonical_symmetry)
                for c in GATE_FRAMES}
    symmetry.update(args.symmetry)
    print(f"| category | frame | pairs ({args.split}) | median | p90 | within 2.5 cm | rms (x, y, z) |")
    print("|---|---|---|---|---|---|---|")
    for category, frames in GATE_FRAMES.items():
        cat_dir = args.objects_dir / category
        if not (cat_dir / "manifest.json").is_file():
            print(f"| {category} | - | no objects at {cat_dir} (dvc repro objects) | | | | |")
            continue
        inst = list_instances(cat_dir, args.split)
        for frame in frames:
            d = np.array([floor_error(a, b, frame, symmetry[category])
                          for a, b in itertools.permutations(inst, 2)]) * 100
            e = np.linalg.norm(d, axis=1)
            rms = np.sqrt((d ** 2).mean(0))
            print(f"| {category} | {frame} | {len(e)} | {np.median(e):.2f} cm | {np.percentile(e, 90):.2f} cm | "
                  f"{(e <= 2.5).mean() * 100:.0f} % | ({rms[0]:.2f}, {rms[1]:.2f}, {rms[2]:.2f}) cm |")


if __name__ == "__main__":
    main()

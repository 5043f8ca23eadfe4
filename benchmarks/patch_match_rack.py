"""Why Patch Match hangs few mugs: how well its registration of one rack's cloud onto another's
finds the peg, with this project's pegs (4-7 mm radius) and with the paper's (5.75-12.5 mm).

    python benchmarks/patch_match_rack.py [--pairs 40] [--racks 10] [--seed 0] [--voxel 0.005]
        [--out metrics/baselines/patch_match_rack.json]

For each kind of rack, `--pairs` pairs of generated racks (reference ranges, the peg radius the
only difference) stand upright at random yaws under the reference cameras; Patch Match's
registration (`rndf.baselines.patch_match.register`, its defaults: seeded RANSAC, then ICP) takes
the first rack's cloud onto the second's, as it takes a demo's rack onto a test rack. The first
rack's peg (base -> tip, its frames) carried by that transform is compared with the second's:
the angle between the two peg directions and the distance between their midpoints (`--voxel`:
the registration's voxel, Patch Match's default 5 mm). The rack's
pole and base are round, so only the peg tells the rack's yaw; a peg that the registration
leaves pointing elsewhere hangs nothing. Writes the per-pair errors and a summary per kind.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from rndf.baselines.patch_match import register
from rndf.geometry import make_pose, transform_points, yaw_rotation
from rndf.objects.dataset import make_procedural
from rndf.objects.instance import list_instances
from rndf.settings import PatchMatchSettings
from rndf.sim import Scene, cameras_from_config

REPO = Path(__file__).resolve().parents[1]
PAPER_PEG_RADIUS = [0.00575, 0.0125]   # the paper's reference racks (R-NDF supp., object sets)


def _peg(inst, pose) -> tuple[np.ndarray, np.ndarray]:
    base, tip = (transform_points(pose, inst.frame(f)[0][None])[0] for f in ("peg_base", "peg_tip"))
    return 0.5 * (base + tip), (tip - base) / np.linalg.norm(tip - base)


def measure(racks, scene, cams, n_pairs: int, rng: np.random.Generator, voxel: float) -> list[dict]:
    top = scene.table_top
    out = []
    for _ in range(n_pairs):
        i, j = rng.choice(len(racks), 2, replace=False)
        clouds, pegs = [], []
        for inst in (racks[i], racks[j]):
            pose = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, top))
            body = scene.add_object(inst, pose, fixed=True)
            clouds.append(scene.observe(cams, [body], max_dist_from_mean=scene.cfg["max_dist_from_mean"])[body])
            scene.remove(body)
            pegs.append(_peg(inst, pose))
        reg = register(clouds[0], clouds[1], voxel=voxel, seed=int(rng.integers(1 << 30)))
        (mid_a, dir_a), (mid_b, dir_b) = pegs
        mid = transform_points(reg.transform, mid_a[None])[0]
        direction = reg.transform[:3, :3] @ dir_a
        out.append({"demo": racks[i].name, "test": racks[j].name, "fitness": reg.fitness,
                    "peg_angle_deg": float(np.degrees(np.arccos(np.clip(direction @ dir_b, -1, 1)))),
                    "peg_midpoint_m": float(np.linalg.norm(mid - mid_b))})
    return out


def summary(rows: list[dict]) -> dict:
    angle = np.array([r["peg_angle_deg"] for r in rows])
    mid = np.array([r["peg_midpoint_m"] for r in rows])
    return {"pairs": len(rows), "median_peg_angle_deg": float(np.median(angle)),
            "median_peg_midpoint_m": float(np.median(mid)),
            "peg_found": float(np.mean((angle <= 20) & (mid <= 0.02))),   # within 20 degrees and 2 cm
            "median_fitness": float(np.median([r["fitness"] for r in rows]))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--racks", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--voxel", type=float, default=PatchMatchSettings.voxel)
    ap.add_argument("--out", default=str(REPO / "metrics" / "baselines" / "patch_match_rack.json"))
    args = ap.parse_args()
    ranges = OmegaConf.to_container(OmegaConf.load(REPO / "conf" / "category" / "rack.yaml").generator)
    scene_cfg = OmegaConf.to_container(OmegaConf.load(REPO / "conf" / "scene" / "reference.yaml"), resolve=True)
    kinds = {"project_pegs": ranges, "paper_pegs": {**ranges, "peg_radius": PAPER_PEG_RADIUS}}
    result = {"command": f"python benchmarks/patch_match_rack.py --pairs {args.pairs} --racks {args.racks} "
                         f"--seed {args.seed} --voxel {args.voxel}", "voxel": args.voxel, "kinds": {}}
    with tempfile.TemporaryDirectory() as tmp, Scene(scene_cfg) as scene:
        cams = cameras_from_config(scene.cfg["cameras"])
        for kind, r in kinds.items():
            make_procedural("rack", r, Path(tmp) / kind, {"train": args.racks}, seed=args.seed)
            racks = list_instances(Path(tmp) / kind / "rack")
            rows = measure(racks, scene, cams, args.pairs, np.random.default_rng(args.seed), args.voxel)
            result["kinds"][kind] = {"peg_radius_m": list(r["peg_radius"]), **summary(rows), "rows": rows}
            s = result["kinds"][kind]
            print(f"{kind}: peg radius {r['peg_radius']}: peg found (20 deg, 2 cm) in {s['peg_found']:.0%} of "
                  f"{s['pairs']} pairs, median angle {s['median_peg_angle_deg']:.1f} deg, median midpoint "
                  f"{100 * s['median_peg_midpoint_m']:.1f} cm")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""Evaluate one category's NDF on unseen validation instances (the split every choice is made on): keypoint transfer (the gate) and
reconstruction; writes models/ndf_<category>.eval.json and prints tables.

    python -m pipelines.eval_ndf category=mug [gate.n_pairs=50] [checkpoint=models/ndf_mug.ckpt]
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import settings_of, to_plain


@stage_main("eval_ndf")
def main(cfg: DictConfig) -> None:
    import torch

    from rndf.evaluation.keypoints import GATE_FRAMES, transfer_errors
    from rndf.evaluation.reconstruction import reconstruction_metrics
    from rndf.io import sha256_file, write_json
    from rndf.models import load_ndf
    from rndf.objects.instance import list_instances

    torch.set_num_threads(int(cfg.threads))
    ndf = load_ndf(cfg.checkpoint, category=cfg.category.name)
    instances = list_instances(Path(cfg.objects_dir) / cfg.category.name, "val")
    tcfg = settings_of("gate", cfg.gate)
    scene = to_plain(cfg.scene)
    results = [transfer_errors(ndf, instances, f, scene, tcfg) for f in GATE_FRAMES[cfg.category.name]]
    recon = reconstruction_metrics(ndf, instances, scene, n_eval=int(cfg.reconstruction_points),
                                   seed=int(cfg.gate.seed))
    out = {"category": cfg.category.name, "checkpoint": cfg.checkpoint,
           # the hash of the bytes loaded (the file may be replaced during a long gate)
           "checkpoint_sha256": ndf.metadata.get("checkpoint_sha256") or sha256_file(cfg.checkpoint),
           "gate": to_plain(cfg.gate),
           "frames": results, "reconstruction": recon,
           "train_metrics": ndf.metadata["metrics"]}
    write_json(cfg.out_path, out)
    print("| category | frame | pairs | median (cm) | p90 (cm) | within 2.5 cm | s / pair |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        print(f"| {cfg.category.name} | {r['frame']} | {r['n_pairs']} | {100 * r['median_m']:.2f} | "
              f"{100 * r['p90_m']:.2f} | {r['within_2.5cm']:.0%} | {r['seconds_per_pair']:.1f} |")
    print(f"reconstruction on {recon['n_instances']} val instances: IoU {recon['iou']:.3f}, "
          f"mean |SDF error| within 1 cm of the surface {1000 * recon['near_surface_abs_err_m']:.1f} mm")


if __name__ == "__main__":
    main()

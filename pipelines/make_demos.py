"""Stage: demonstrations, one MCAP file per demo, each verified by the task's success check."""

from __future__ import annotations

import time
from pathlib import Path

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import to_plain


def make_demos(cfg: DictConfig) -> list[Path]:
    from rndf.demos.make import make_demos as make
    from rndf.io import atomic_dir, sha256_file
    from rndf.objects.instance import list_instances
    from rndf import __version__
    from rndf.provenance import config_hash
    from rndf.tasks.spec import TaskSpec

    task = TaskSpec.from_config(to_plain(cfg.task))
    objects = Path(cfg.objects_dir)
    parents = list_instances(objects / task.parent, cfg.split)
    children = list_instances(objects / task.child, cfg.split)
    resolved = to_plain(cfg)
    # no git revision: a demo's bytes depend only on seed, config and objects (dvc.lock ties the code)
    provenance = {"rndf_version": __version__, "config_sha256": config_hash(resolved), "seed": cfg.seed,
                  "parent_objects_manifest_sha256": sha256_file(objects / task.parent / "manifest.json"),
                  "child_objects_manifest_sha256": sha256_file(objects / task.child / "manifest.json")}
    with atomic_dir(cfg.out_dir) as tmp:
        paths = make(task, parents, children, to_plain(cfg.scene),
                     int(cfg.n_demos), int(cfg.seed), tmp, provenance)
    return [Path(cfg.out_dir) / p.name for p in paths]


@stage_main("make_demos")
def main(cfg: DictConfig) -> None:
    t0 = time.perf_counter()
    paths = make_demos(cfg)
    print(f"make_demos: {cfg.task.name}: {len(paths)} verified demos in {time.perf_counter() - t0:.1f} s "
          f"-> {cfg.out_dir}")


if __name__ == "__main__":
    main()

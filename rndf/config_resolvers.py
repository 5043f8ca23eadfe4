"""OmegaConf resolvers the configs in conf/ use; registered when `rndf` is imported.

`${per_job:PATH}`: PATH in a single run; in a Hydra multirun, PATH's last component inside the
job's own output dir, so the jobs of a sweep neither resume nor overwrite each other's run
dirs, checkpoints or results (the committed files under models/ stay as they are).
"""

from __future__ import annotations

from pathlib import Path


def per_job(path: str) -> str:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    if not HydraConfig.initialized():     # composed outside a Hydra app (the compose API, tests)
        return path
    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return path
    return str(Path(hc.runtime.output_dir) / Path(path).name)


def register() -> None:
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("per_job"):
        OmegaConf.register_new_resolver("per_job", per_job)

"""Write params.yaml: the root config (conf/config.yaml) composed and resolved, for DVC.

    python -m pipelines.export_params [override ...]    # e.g. profile=quick

`dvc exp run -S key=value` composes the same tree itself (DVC's Hydra integration); a test
checks that the committed params.yaml equals a fresh composition, so it cannot drift from conf/.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pipelines._run import CONF_DIR, check_group_overrides
from rndf.io import write_text

HEADER = "# Generated from conf/ by `python -m pipelines.export_params`; edit conf/, not this file.\n"


def composed_params(overrides: list[str] | None = None) -> str:
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="config", overrides=overrides or [])
    return OmegaConf.to_yaml(cfg, resolve=True, sort_keys=False)


def main() -> None:
    args = sys.argv[1:]
    check_group_overrides("export_params", args)
    out = Path("params.yaml")
    write_text(out, HEADER + composed_params(args))
    print(f"export_params: wrote {out}")


if __name__ == "__main__":
    main()

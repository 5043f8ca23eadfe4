"""What every stage entry point shares: a Hydra main whose user errors are one clear line."""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Callable, TypeVar

import hydra
from omegaconf import DictConfig

from rndf.errors import RndfError

T = TypeVar("T")
CONF_DIR = Path(__file__).resolve().parents[1] / "conf"


def check_group_overrides(stage: str, argv: list[str]) -> None:
    """Refuse `group=option` overrides naming no config file, before Hydra's multi-line report."""
    for arg in argv:
        if "=" not in arg or arg.startswith(("-", "hydra.", "+", "~")):
            continue
        key, value = arg.split("=", 1)
        group = CONF_DIR / key
        if not group.is_dir():
            continue
        known = sorted(p.stem for p in group.glob("*.yaml"))
        for option in value.split(","):
            if option not in known:
                print(f"{stage}: error: unknown {key} '{option}'; choose one of {', '.join(known)}",
                      file=sys.stderr)
                sys.exit(2)


def stage_main(config_name: str) -> Callable[[Callable[[DictConfig], None]], Callable[[], None]]:
    """`@stage_main("make_objects")`: Hydra main over conf/, with RndfError -> one line, exit 2."""

    def wrap(fn: Callable[[DictConfig], None]) -> Callable[[], None]:
        @hydra.main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")
        def hydra_entry(cfg: DictConfig) -> None:
            try:
                fn(cfg)
            except RndfError as exc:
                print(f"{config_name}: error: {exc}", file=sys.stderr)
                sys.exit(2)

        @functools.wraps(fn)
        def main() -> None:
            check_group_overrides(config_name, sys.argv[1:])
            hydra_entry()

        return main

    return wrap

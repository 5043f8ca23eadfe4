"""What every stage entry point shares: a Hydra main whose user errors are one clear line."""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Callable, TypeVar

import hydra
from omegaconf import DictConfig

from rndf.config_store import to_plain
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


def apply_params_file(cfg: DictConfig) -> DictConfig:
    """With `params_file=params.yaml` (as every DVC stage passes it), what that file changes
    relative to a fresh composition of conf/ is applied to the stage's config.

    `dvc exp run -S key=value` writes such changes there (DVC's Hydra composition of conf/), and
    this is how they reach the stage. The comparison is leaf by leaf against conf/ composed with
    the same group choices (profile=, model=, scene=), so the stage's own keys and its command-line
    overrides stay as they are unless the file changes the same key."""
    import yaml
    from omegaconf import OmegaConf, open_dict

    path = cfg.get("params_file")   # absent from the configs that do not include conf/config.yaml (report)
    if not path:
        return cfg
    if not Path(path).is_file():
        raise RndfError(f"params_file {path} does not exist; run `python -m pipelines.export_params`")
    params = yaml.safe_load(Path(path).read_text()) or {}
    params.pop("params_file", None)
    base = _fresh_root_config()
    unknown = sorted(set(params) - set(base))
    if unknown:
        raise RndfError(f"params_file {path} has keys conf/ does not know: {', '.join(unknown)} "
                        "(regenerate it with `python -m pipelines.export_params`)")
    changes = list(_changed_leaves(params, base))
    if not changes:
        return cfg
    with open_dict(cfg):
        for key, value in changes:
            OmegaConf.update(cfg, key, value, merge=False)
    return cfg


def _fresh_root_config() -> dict:
    """conf/config.yaml composed with the group choices of this run, resolved."""
    from hydra import compose
    from hydra.core.hydra_config import HydraConfig

    choices = HydraConfig.get().runtime.choices
    groups = [f"{g}={choices[g]}" for g in ("profile", "scene", "model") if g in choices]
    return to_plain(compose(config_name="config", overrides=groups))


def _changed_leaves(new, old, prefix: str = ""):
    """(dotted key, value) where `new` differs from `old`; lists count as leaves."""
    for key, value in new.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and isinstance(old.get(key), dict):
            yield from _changed_leaves(value, old[key], dotted + ".")
        elif key not in old or old[key] != value:
            yield dotted, value


def stage_main(config_name: str) -> Callable[[Callable[[DictConfig], None]], Callable[[], None]]:
    """`@stage_main("make_objects")`: Hydra main over conf/, with RndfError -> one line, exit 2."""

    def wrap(fn: Callable[[DictConfig], None]) -> Callable[[], None]:
        @hydra.main(config_path=str(CONF_DIR), config_name=config_name, version_base="1.3")
        def hydra_entry(cfg: DictConfig) -> None:
            try:
                fn(apply_params_file(cfg))
            except RndfError as exc:
                print(f"{config_name}: error: {exc}", file=sys.stderr)
                sys.exit(2)

        @functools.wraps(fn)
        def main() -> None:
            check_group_overrides(config_name, sys.argv[1:])
            if not any(a.startswith("hydra.job.name=") for a in sys.argv[1:]):
                sys.argv.append(f"hydra.job.name={config_name}")   # not `_run`, this module's name
            hydra_entry()

        return main

    return wrap

"""Hydra imports every module of the `hydra_plugins` namespace when it starts: this one stores
rndf's settings dataclasses in its ConfigStore (`rndf.config_store`), so that conf/ composes in
any Hydra process of the environment (the stages, the compose API, `dvc exp run`)."""

from rndf.config_store import register

register()

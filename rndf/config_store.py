"""The settings dataclasses of rndf.settings as Hydra structured configs.

Each dataclass below is stored in Hydra's ConfigStore as `schema/<name>`; the YAML in conf/ that
configures it starts from that node (`- /schema/<name>@<key>` in its defaults list) and sets only
the values a stage or preset changes, so a default is written once, beside its field, and a key
the dataclass does not have is an error when the config is composed. Choices are enums.

Every Hydra process of this environment registers them (the Hydra plugin `hydra_plugins.rndf_schemas`
calls `register` when Hydra scans its plugins: the stages, the compose API, `dvc exp run`).

    cfg = compose("evaluate")                      # conf/evaluate.yaml on top of the schemas
    localize = settings_of("localize", cfg.eval.localize)   # a LocalizeSettings
    plain = to_plain(cfg)                          # resolved dicts of builtins (enums as strings)
"""

from __future__ import annotations

# schema name -> the dataclass of rndf.settings that conf/ builds the config node on
SCHEMAS = {
    "ndf": "NDFConfig",                       # conf/model/<m>.yaml
    "localize": "LocalizeSettings",           # conf/eval/localize, build_targets.localize
    "clearance": "ClearanceStep",             # evaluate eval.clearance
    "local_registration": "RegistrationStep",   # evaluate eval.local_registration
    "refine": "RefineSettings",               # evaluate eval.refine, conf/refine/<t>.yaml
    "candidates": "CandidateSettings",        # evaluate eval.candidates (task candidates)
    "segmentation": "SegmentationConfig",     # evaluate eval.segmentation
    "patch_match": "PatchMatchSettings",      # evaluate eval.patch_match
    "ebm": "EBMConfig",                       # train_ebm ebm
    "augment": "AugmentConfig",               # train_ebm / train_pose_regression augment
    "perturbation": "PerturbationConfig",     # train_ebm perturbation
    "pose_regression": "PoseRegressionConfig",   # train_pose_regression model_config
    "gate": "TransferConfig",                 # eval_ndf gate
    "robot": "RobotSettings",                 # rndf.robot.Panda, evaluate eval.robot
    "grasp": "GraspSettings",                 # evaluate eval.grasp (rndf.robot.grasp)
}


def schema(name: str) -> type:
    """The dataclass of `schema/<name>`."""
    import rndf.settings

    return getattr(rndf.settings, SCHEMAS[name])


def register() -> None:
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    for name in SCHEMAS:
        store.store(group="schema", name=name, node=schema(name))


def settings_of(name: str, node):
    """The dataclass of `schema/<name>` holding `node`'s values: a composed config node, or a plain
    one (a resolved copy, a dict), whose missing keys take the dataclass's defaults."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from rndf.errors import RndfError

    values = to_plain(node) if OmegaConf.is_config(node) else node   # interpolations resolved where they are
    try:
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(schema(name)), values))
    except OmegaConfBaseException as exc:     # a key the dataclass does not have, a wrong type or choice
        raise RndfError(f"{name} settings: {str(exc).splitlines()[0]}") from None


def to_plain(node, resolve: bool = True):
    """A config node as builtin containers (resolved; enums as their names, which are their values):
    what checkpoints, hashes and JSON records hold."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(node, resolve=resolve, enum_to_str=True)

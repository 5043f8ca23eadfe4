"""A task as read from `conf/task/<name>.yaml`: its two categories, relation and success check."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from rndf.config_store import to_plain
from rndf.errors import RndfError
from rndf.tasks.placement import PLACEMENTS
from rndf.tasks.relations import RELATIONS


@dataclass(frozen=True)
class SuccessSpec:
    settle_steps: int = 480          # 2 s at 240 Hz with the child released
    flip_steps: int = 240            # 1 s with the parent turned upside down
    upright_deg: float | None = None  # child's z axis within this of world up after settling
    contact_margin: float = 0.002    # metres: "in contact" tolerance after settling
    lift: float = 0.3                # flip test: gap between the fallen child and the raised parent
    # where the settled child must be (a name in rndf.tasks.placement.PLACEMENTS); None: anywhere
    # the parent holds it (the supplementary's criteria and the overlap limit alone)
    placement: str | None = None


@dataclass(frozen=True)
class RelationSpec:
    """How the oracle (demonstrations, tests) places the child relative to the parent."""

    kind: str                         # a name in rndf.tasks.relations.RELATIONS: hang, rest_on
    parent_frame: str
    child_frame: str
    parent_base_frame: str | None = None   # hang: the axis runs from this frame to parent_frame
    along: tuple[float, float] = (0.5, 0.5)  # hang: where on that axis, as a fraction base -> tip
    clearance: float = 0.001          # rest_on: gap left above the first non-penetrating height


@dataclass(frozen=True)
class TaskSpec:
    name: str
    parent: str                       # category names
    child: str
    relation: RelationSpec
    success: SuccessSpec = field(default_factory=SuccessSpec)
    local_registration: bool = False  # R-NDF's frames registered by the demos' patches (chosen on train trials)
    # the categories whose NDFs describe the two objects (task `<role>.ndf`; None: their own category,
    # another for an object set of a category's variants, e.g. the multi-peg racks described by the rack's)
    parent_ndf_category: str | None = None
    child_ndf_category: str | None = None
    # how a demonstration grasps the child and the placing hand's approach (rndf.robot.grasp.GraspRule;
    # None: the task declares none, and the robot cannot execute it)
    grasp: object = None

    @property
    def parent_ndf(self) -> str:
        return self.parent_ndf_category or self.parent

    @property
    def child_ndf(self) -> str:
        return self.child_ndf_category or self.child

    @classmethod
    def from_config(cls, cfg: Mapping) -> "TaskSpec":
        try:
            rel = dict(cfg["relation"])
            if "along" in rel:
                rel["along"] = tuple(float(v) for v in rel["along"])
            # a task file may leave out success and local_registration: the specs' defaults
            task = cls(name=str(cfg["name"]), parent=str(cfg["parent"]["category"]),
                       child=str(cfg["child"]["category"]), relation=RelationSpec(**rel),
                       success=SuccessSpec(**dict(cfg.get("success") or {})),
                       local_registration=bool(cfg.get("local_registration", cls.local_registration)),
                       parent_ndf_category=cfg["parent"].get("ndf"), child_ndf_category=cfg["child"].get("ndf"),
                       grasp=_grasp_rule(cfg.get("grasp")))
        except (KeyError, TypeError) as exc:
            raise RndfError(f"task config is incomplete or malformed ({exc}); see conf/task/") from None
        try:
            task.check()
        except RndfError as exc:
            raise RndfError(f"task {task.name}: {exc}") from None
        return task

    def check(self) -> None:
        """The relation kind and the placement check are known names, and the kind has its fields."""
        kind = RELATIONS[self.relation.kind]
        missing = [f for f in kind.needs if getattr(self.relation, f) is None]
        if missing:
            raise RndfError(f"relation.kind={self.relation.kind} needs relation.{', relation.'.join(missing)}")
        if self.success.placement is not None:
            PLACEMENTS[self.success.placement]   # an unknown name raises
        if self.grasp is not None:
            self.grasp.check()
            if self.grasp.approach == "parent_axis" and self.relation.parent_base_frame is None:
                raise RndfError("grasp.approach=parent_axis needs relation.parent_base_frame (the axis's base)")


def _grasp_rule(cfg: Mapping | None):
    if cfg is None:
        return None
    from rndf.robot.grasp import GraspRule

    return GraspRule.from_dict(cfg)


def load_task(name: str) -> TaskSpec:
    """The task of `conf/task/<name>.yaml` (for library users and tests; pipelines use Hydra)."""
    from pathlib import Path

    from omegaconf import OmegaConf

    path = Path(__file__).resolve().parents[2] / "conf" / "task" / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise RndfError(f"unknown task '{name}'; known tasks: {', '.join(known)}")
    return TaskSpec.from_config(to_plain(OmegaConf.load(path)))

"""The settings of rndf's components, each default set once, here, with its meaning.

Plain dataclasses (no torch, no simulator), so that importing them is cheap: Hydra registers
them as structured configs in every process (`rndf.config_store`), and conf/ builds on them.
Each component's module imports its own (`from rndf.models.ndf import NDFConfig` still works).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from enum import StrEnum
from pathlib import Path
from typing import Any

from rndf.errors import RndfError

# the group eval/localize of pipelines.evaluate: `LocalizeSettings.preset(<name>)` reads <name>.yaml
LOCALIZE_PRESETS = Path(__file__).resolve().parents[1] / "conf" / "eval" / "localize"
ROLES = ("parent", "child")


def _plain(settings) -> dict:
    """A settings dataclass as a dict of builtins (enums as their string values): what checkpoints hold."""
    return {k: str(v) if isinstance(v, StrEnum) else v for k, v in asdict(settings).items()}


class Pooling(StrEnum):
    mean = "mean"                 # the reference
    attention = "attention"


@dataclass
class NDFConfig:
    encoder_width: int = 128      # hidden channels of the encoder blocks (paper 128)
    latent_dim: int = 256         # L, vectors in the latent Z (paper 256)
    decoder_width: int = 256      # H (paper 256)
    n_blocks: int = 5             # VN ResNet blocks of the encoder
    knn: int = 20                 # 0: per-point first layer (collapses; kept for the ablation)
    normalize_scale: bool = False   # the centred cloud divided by its own scale (size-normalised input)
    normalize_latent: bool = False  # divide Z by the RMS norm of its vectors (see NDF.encode)
    edge_normalize: bool = False    # edge offsets and cross products in units of the mean edge length
    vn_slope: float = 0.2           # negative slope of the VN leaky ReLUs (the reference value)
    init_gain: float = 1.0          # VN linear init gain (sqrt(3) keeps feature scale through depth)
    radial_input: bool = True       # decoder input includes |x|^2 (the reference); see SDFDecoder
    pooling: Pooling = Pooling.mean   # final encoder pooling
    canonical_head: bool = False    # decoder head predicting canonical object coordinates (training aid)
    frame_head: bool = False        # encoder head predicting the object's axes and centre (training aid)
    canonical_descriptor_weight: float = 0.0  # > 0: the canonical head's output, times this, joins the descriptor
    part_head: int = 0              # > 0: decoder head predicting the query's distance to this many semantic frames
    part_descriptor_weight: float = 0.0  # > 0: the part head's output, times this, joins the descriptor
    part_offset: bool = False       # the part head predicts each frame's offset vector (equivariant), its norm the distance
    input_scale: float = 10.0     # the cloud's units multiplied by this otherwise (the reference)

    @classmethod
    def from_dict(cls, d: dict) -> "NDFConfig":
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k in d})

    def to_dict(self) -> dict:
        return _plain(self)


class Dof(StrEnum):
    rigid = "rigid"
    rotation = "rotation"          # a turn about the child's centroid only
    translation = "translation"


@dataclass
class EBMConfig:
    hidden: int = 128            # width of the per-point MLP
    features: int = 6            # per-point features summed into the energy
    n_points: int = 128          # child points the energy is evaluated on (spec: 1000; the CPU default)
    steps: int = 8               # gradient steps (unrolled in training; spec A3)
    # initial step gains a_t, a_r, learned (the spec's fixed 10 / 20 saturate the bounded steps for
    # an energy of learned scale)
    step_gain_translation: float = 0.3    # a_t
    step_gain_rotation: float = 30.0      # a_r
    max_step_translation: float = 0.02    # s_t, metres per step (tanh bound)
    max_step_rotation: float = 0.1        # s_r, radians per step
    dof: Dof = Dof.rigid         # what the unrolled refinement moves in training (Refiner.run)

    def to_dict(self) -> dict:
        return _plain(self)

    @classmethod
    def from_dict(cls, d: dict) -> "EBMConfig":
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(d) - known)
        if unknown:
            from rndf.errors import RndfError

            raise RndfError(f"unknown EBM config keys: {', '.join(unknown)}")
        return cls(**d)


@dataclass
class LocalizeSettings:
    n_inits: int = 10              # poses optimised at once (random ones unless frame_inits)
    n_iters: int = 150             # Adam steps
    lr: float = 1e-2               # Adam step size
    lr_final: float | None = None  # the step size falls to this along a half cosine (None: lr throughout)
    n_points: int = 1000           # clouds are subsampled to this many points
    n_query: int | None = None     # localise with this many of the query points (None: all)
    reach: float | None = None     # keep the query origin within reach x the cloud's radius of its centroid
    surface_weight: float = 0.0    # weight of the query points' distances to the cloud (targets' distance_*)
    surface_clip: float = 0.1      # metres: distances are clipped here
    prune_after: Any = None        # int or list of ints: after this many iterations only the prune_keep best inits go on (lists: in stages)
    prune_keep: Any = None         # int or list of ints
    frame_inits: int = 0           # this many inits from the demos' query poses on the predicted object frame
    # the roles (parent, child) whose frame inits also start turned by each of `turns_deg` about the
    # query frame's x and its y axis (180: upside down): hypotheses an ambiguity of the descriptors hides
    flip_roles: list[str] = field(default_factory=list)
    turns_deg: list[float] = field(default_factory=lambda: [180.0])   # degrees
    # a parent resting on the support plane: each init's final loss + up_weight x (1 - cos)/2 of its
    # query frame's up against the demos' (they rest too) picks the result (0: the loss alone)
    up_weight: float = 0.0
    support_gap: float = 0.01      # metres: a parent cloud reaching this close to the support plane rests on it

    @classmethod
    def preset(cls, name: str) -> "LocalizeSettings":
        """The settings of conf/eval/localize/<name>.yaml, as `pipelines.evaluate eval/localize=<name>`
        localises (`frames`: the default, `random`: for NDFs without a frame head)."""
        from omegaconf import OmegaConf
        from omegaconf.errors import OmegaConfBaseException

        path = LOCALIZE_PRESETS / f"{name}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in LOCALIZE_PRESETS.glob("*.yaml"))
            raise RndfError(f"unknown localisation preset '{name}'; choose one of {', '.join(known)}")
        values = OmegaConf.load(path)
        values.pop("defaults", None)        # the preset's schema: this class
        try:
            return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(cls), values))
        except OmegaConfBaseException as exc:   # a key LocalizeSettings does not know, a wrong type
            raise RndfError(f"{path}: {str(exc).splitlines()[0]}") from None


@dataclass
class CandidateSettings:
    """Several placements where the parent offers more than one (a rack's pegs): the parent's
    localisation also starts from its frame inits turned about the predicted object frame's up
    axis, and the K best distinct minima are kept, ranked by their final loss."""
    k: int = 1                     # candidates kept (1: the best localisation alone)
    # degrees: each parent frame init also turned by each of these about the predicted up axis
    spin_deg: list[float] = field(default_factory=list)
    min_distance: float = 0.03     # metres: minima whose query origins lie closer than this ...
    min_angle_deg: float = 45.0    # ... and whose query frames turn by less than this are one minimum


@dataclass
class RefineSettings:
    steps: int = 8                 # gradient steps on the energy
    n_parent_points: int = 1000    # parent points encoded for the energy
    gain_scale: float = 1.0        # multiplies the learned step gains
    dof: Dof | None = None         # what the descent moves; None: as the energy was trained (its EBMConfig.dof)
    max_step_translation: float | None = None   # metres per step; None: the energy's trained bound
    max_step_rotation: float | None = None      # radians per step; None: the energy's trained bound


@dataclass
class ClearanceSettings:
    clearance: float = 0.002       # metres every tested point must stay outside the other object
    max_push: float = 0.025        # longest translation tried (metres; chosen on train trials: docs/relational.md)
    step: float = 0.001            # translation lengths tried: step, 2 step, ... max_push
    n_directions: int = 64         # directions tried at each length (a Fibonacci sphere)
    max_behind: float = 0.02       # see DepthViews.inside
    two_way: bool = True           # also test the parent's points against the child (else the child's alone)
    n_points: int = 1500           # each object's tested points near the other (a random subset)
    witnesses: int = 8             # points kept per direction to reject it cheaply at the next length (0: test all)
    seed: int = 0                  # the random subset of tested points
    # also clear the child from every other object the views name `obstacle` (an unsegmented scene's
    # clusters neither role got: distractors): the collision cost of supp. A7 (off until chosen on val trials)
    obstacles: bool = False
    # metres: a point this far behind an obstacle's observed surface may be inside it (its max_behind;
    # small: a distractor is often hollow, a cup whose cavity the views take for its inside)
    obstacle_max_behind: float = 0.005


class RegistrationDof(StrEnum):
    # the localised orientation is kept (R-NDF's is good to a few degrees, its position to 1-3 cm)
    translation = "translation"
    # Open3D's ICP, which tilts a bowl's patch along a differently curved bowl
    rigid = "rigid"


class Estimation(StrEnum):
    point_to_point = "point_to_point"
    # spins symmetric parts, and diverged on a narrower mug (docs/relational.md "Local registration")
    point_to_plane = "point_to_plane"


class Choose(StrEnum):
    best = "best"     # the demo of the best fit (fitness, then RMSE)
    mean = "mean"     # the mean of the fitting demos' refinements


@dataclass
class LocalRegistrationSettings:
    # ICP correspondence distances, coarse to fine (metres): they must stay above the shape difference
    # between instances, or a patch of a wider rim latches onto one side of a narrower one
    distances: list[float] = field(default_factory=lambda: [0.03, 0.015])
    iterations: int = 30                          # ICP iterations per distance
    tolerance: float = 1e-4                       # metres: a distance's iterations stop at a step shorter than this
    voxel: float = 0.003                          # test cloud and patches downsampled to this
    dof: RegistrationDof = RegistrationDof.translation   # what the registration moves
    estimation: Estimation = Estimation.point_to_point   # ICP's error (dof rigid)
    choose: Choose = Choose.best                  # how the fitting demos' refinements make one
    min_fitness: float = 0.5                      # a demo whose patch fits less (at the last distance) is not used
    score_distance: float = 0.005                 # demos are ranked by the patch's share this close, after ICP
    max_shift: float = 0.03                       # a refined query origin farther than this is rejected
    max_rotation_deg: float = 45.0                # (a symmetric part may spin about its axis: harmless)
    roles: list[str] = field(default_factory=lambda: list(ROLES))   # which frames to refine (parent, child)


@dataclass
class SegmentationConfig:
    plane_distance: float = 0.004     # metres: RANSAC inlier distance, and what counts as the table
    plane_iterations: int = 1000      # RANSAC iterations of the table plane
    above_table: float = 0.003        # metres: points nearer the plane than this are the table's too
    workspace_half: list[float] = field(default_factory=lambda: [0.4, 0.4])   # metres: |x|, |y| about the table centre kept
    max_height: float = 0.5           # metres above the table kept
    voxel: float = 0.004              # metres: DBSCAN runs on one point per voxel
    eps: float = 0.012                # metres: DBSCAN neighbourhood
    min_points: int = 8               # DBSCAN core-point count (on the voxels)
    min_cluster_points: int = 150     # smaller clusters (specks, edges of the table) are dropped

    def to_dict(self) -> dict:
        return _plain(self)


class Ransac(StrEnum):
    open3d = "open3d"     # Open3D's feature-matching RANSAC (parallel threads: not reproducible)
    seeded = "seeded"     # this module's own, `seeded_ransac` (the same inputs and seed: the same pose)


@dataclass
class PatchMatchSettings:
    voxel: float = 0.005           # metres: clouds downsampled to this before FPFH features and ICP
    ransac_iters: int = 20000      # RANSAC hypotheses per registration
    ransac: Ransac = Ransac.seeded


@dataclass
class AugmentConfig:
    n_parent_points: int = 1000      # points of each augmented cloud
    n_child_points: int = 256
    scale_spread: float = 0.1        # per-axis scale in [1 - s, 1 + s]
    skew: float = 0.05               # off-diagonal terms in [-k, k]
    occlusion_p: float = 0.5         # chance of keeping only what a random camera sees
    camera_distance: float = 1.0     # metres from the cloud's centroid
    cut_p: float = 0.3               # chance of cutting the cloud by a random plane
    cut_keep_min: float = 0.6        # a cut keeps at least this fraction of the points
    noise_std: float = 0.002         # metres


@dataclass
class PerturbationConfig:
    """The random small rigid motion of the child that the relation energy learns to undo."""
    max_translation: float = 0.05    # metres per axis
    max_rotation_deg: float = 15.0   # per Euler angle
    hold_fraction: float = 0.0       # samples perturbed only by hold_scale x the bounds above
    hold_scale: float = 0.1          # (of the hold_fraction)

    def __post_init__(self):
        if not 0.0 <= self.hold_fraction <= 1.0 or self.hold_scale < 0.0:
            raise RndfError(f"perturbation.hold_fraction must be in [0, 1] and perturbation.hold_scale >= 0, not "
                            f"{self.hold_fraction} and {self.hold_scale}")


@dataclass
class PoseRegressionConfig:
    hidden: int = 256          # width of the two hidden layers (the paper's Table 4)
    n_layers: int = 2          # hidden layers
    n_points: int = 1000       # points of each cloud the encoders see
    translation_scale: float = 0.1   # metres per unit of the translation output

    @classmethod
    def from_dict(cls, d: dict) -> "PoseRegressionConfig":
        unknown = sorted(set(d) - set(cls.__dataclass_fields__))
        if unknown:
            raise RndfError(f"pose regression config: unknown keys {', '.join(unknown)}")
        return cls(**d)

    def to_dict(self) -> dict:
        return _plain(self)


@dataclass
class TransferConfig:
    """The keypoint gate: a query set near a keypoint of instance A, localised on instance B."""
    n_pairs: int = 50              # (A, B) pairs of validation instances
    query_std: float = 0.015       # metres: the query set's spread about the keypoint
    n_query: int = 500             # query points
    n_points: int = 1000           # points of each observed cloud
    n_inits: int = 10              # random inits of the localisation on B
    n_iters: int = 150             # its Adam steps
    lr: float = 1e-2               # Adam step size
    # latent-Procrustes inits start in wrong low-loss basins (docs/ndf.md, "The keypoint gate")
    procrustes_inits: int = 0
    seed: int = 0                  # the pairs, poses, views and inits drawn
    diagnose: bool = False   # also the loss at the true pose, and where a run started there ends
    # B = A's own instance (in its own random pose): the error then measures how the descriptors
    # change between partial views of one shape, not between shapes (pairs drawn from the
    # gate's random stream, as the gate draws them)
    same_instance: bool = False


@dataclass
class RobotSettings:
    """The Panda (rndf.robot): where it stands, its home pose, IK, collision checks, planning, speed."""
    base: list[float] = field(default_factory=lambda: [0.0, 0.0])   # x, y of the base on the table top (its edge)
    base_yaw_deg: float = 0.0      # the base faces +x (the table) at 0
    # joint angles the arm starts at and IK's first seed (the Panda's usual ready pose)
    home: list[float] = field(default_factory=lambda: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    ik_tries: int = 12             # IK restarts (the first from home, then random seeds in the limits)
    ik_position_tol: float = 0.002     # metres: a solution must be this close ...
    ik_rotation_tol_deg: float = 2.0   # ... and turned this little from the pose asked for
    collision_margin: float = 0.003    # metres: bodies nearer than this count as touching
    plan_seconds: float = 10.0     # the planner's time for one path (RRT-Connect)
    shortcut_steps: int = 200      # steps of OMPL's shortcutting (reduceVertices) of the found path (0: none)
    resolution: float = 0.005      # validity checks along a motion, as a fraction of the joint space's extent
    max_joint_speed: float = 1.0   # rad/s: a trajectory's waypoints are timed so no joint moves faster
    pre_grasp: float = 0.08        # metres: the hand comes to a grasp straight along its approach axis from this far
    lift: float = 0.15             # metres: the grasped child is lifted this far up before it is carried
    hold_steps: int = 480          # the grasp test (eval.execution=grasp): physics steps held after the lift (2 s)
    drop_tolerance: float = 0.03   # metres: a child that moved this far in the hand since the grasp has dropped
    seed: int = 0


# the evaluation's own settings of two inference steps: whether it runs them, on top of the steps' settings
def _base(step, base: type):
    return base(**{f.name: getattr(step, f.name) for f in fields(base)})


@dataclass
class GraspSettings:
    """Localising grasps on a new child (rndf.robot.grasp, eval.grasp)."""
    n_query: int = 300             # query points in the hand's frame (two thirds between the fingers)
    random_inits: int = 8          # inits besides the demos' query poses on the predicted object frame
    n_iters: int = 60              # Adam steps
    lr: float = 1e-2
    n_points: int = 1000           # the child's cloud subsampled to this many points
    surface_weight: float = 0.3    # weight of the query points' distances to the cloud (as the relations')
    k: int = 2                     # distinct candidates per azimuth of the rule, all ranked by score (the retries)
    min_distance: float = 0.02     # metres: minima closer than this ...
    min_angle_deg: float = 30.0    # ... and turned by less than this are one candidate
    collision_weight: float = 1.0  # the A7 cost: x the share of hand points in the table or other objects
    clearance: float = 0.005       # metres: hand points nearer than this to another object's points collide


@dataclass
class ClearanceStep(ClearanceSettings):
    enabled: bool = True           # the final step of every method but the oracle

    def settings(self) -> ClearanceSettings:
        return _base(self, ClearanceSettings)


@dataclass
class RegistrationStep(LocalRegistrationSettings):
    enabled: bool = False          # on where the task's config says `local_registration: true`
    patches: str = ""              # the task's demo patches (pipelines.build_patches)

    def settings(self) -> LocalRegistrationSettings:
        return _base(self, LocalRegistrationSettings)

# Root configuration. Every stage config includes it; DVC composes it into params.yaml.
defaults:
  - profile: default
  - scene: reference
  - model: default
  - _self_

seed: 0
data_root: data
# DVC stages pass params_file=params.yaml: its values (what `dvc exp run -S` changed) win
params_file: null
categories: [mug, bowl, bottle, rack, container]
# every object set the DVC graph's objects stage makes (conf/category/<set>.yaml): the categories
# and their variants, sets described by a category's NDF (multi_rack: the rack's) with no NDF of their own
object_sets: [mug, bowl, bottle, rack, container, multi_rack]
# The tasks (conf/task/<name>.yaml) with their parent and child object sets and the categories whose
# NDFs describe them, as the DVC graph runs them per task (tests/pipelines checks they agree with
# the task files)
tasks:
  mug_on_rack: {parent: rack, child: mug, parent_ndf: rack, child_ndf: mug}
  bowl_on_mug: {parent: mug, child: bowl, parent_ndf: mug, child_ndf: bowl}
  bottle_in_container: {parent: container, child: bottle, parent_ndf: container, child_ndf: bottle}
  mug_on_multi_rack: {parent: multi_rack, child: mug, parent_ndf: rack, child_ndf: mug}
# The evaluation matrix of the DVC graph: every task x pose x method (conf/method/<name>.yaml);
# the reference methods read no learned file
evaluation:
  poses: [upright, arbitrary, both_arbitrary]
  methods: [rndf, rndf_ebm]
  reference_methods: [oracle, patch_match]
  # methods with a training stage and an evaluation stage of their own (dvc.yaml train_<name>, evaluate_<name>)
  trained_baselines: [pose_regression]
objects:
  out_dir: ${data_root}/objects
  # with make_objects n=N (or imported meshes): the fractions of N in the val and test splits
  # (train: demos and training; val: every choice; test: the evaluation alone; rndf/objects/splits.py)
  val_fraction: 0.1
  test_fraction: 0.2
  # the splits whose instances draw the category's `widened` ranges (conf/category/<c>.yaml): shapes
  # real meshes have beyond the reference ranges, for training and for every choice; the test split
  # draws the reference ranges, the distribution the evaluation matrix measures ([]: every split does)
  widened_splits: [train, val]
  # generated instances whose visual mesh gets one defect of real assets, repaired as the importer
  # repairs (rndf/objects/corrupt.py): this fraction of the instances of these splits; the
  # collision parts stay clean (0: none; the test split stays clean)
  corruption: {fraction: 0.3, splits: [train, val], kinds: [faceted, open_bottom, open_rim, holes],
               shell: "${objects.import.shell}"}
  import:                  # user meshes (make_objects source_dir=..., task.<role>.mesh_dir=...)
    # metres per mesh unit: a number; auto = the unit (m, dm, cm, mm, in) that puts the mesh's height
    # within a factor 1.5 of the category's import_height (its true size), else as null; null = rescaled
    # to a height drawn from the category's import_height
    mesh_scale: auto
    shell: 0.003           # metres: thickness given to open or single-sided surfaces
    coacd: {threshold: 0.05, max_convex_hull: 32, resolution: 1000, mcts_iterations: 100}

sdf:
  out_dir: ${data_root}/sdf
  near_sigmas: [0.005, 0.02]   # std of the near-surface offsets, in normalised (unit box) units

ndf_data:
  out_dir: ${data_root}/ndf_data
  n_cameras: [1, 4]
  camera_distance: [0.6, 1.2]  # metres from the object
  camera_pitch_deg: [-70, -10]
  upright_fraction: 0.5        # the rest are arbitrary SO(3) poses held in the air
  scale: [0.8, 1.2]            # uniform scale factor range
  anisotropic_fraction: 0.3    # samples with an independent scale per axis
  anisotropic_spread: 0.15     # per-axis factor drawn in [1 - s, 1 + s] around the uniform scale
  depth_noise_std: 0.0005      # metres, per pixel
  position_jitter: 0.08        # metres, object position around the table centre

hydra:
  run:
    dir: outputs/hydra/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/hydra/${hydra.job.name}/multirun_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false

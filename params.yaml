# Generated from conf/ by `python -m pipelines.export_params`; edit conf/, not this file.
profile:
  name: default
  objects:
    n_train: 40
    n_val: 10
    n_test: 50
    visual_segments: 48
    collision_segments: 16
  sdf:
    n_points: 100000
    near_fraction: 0.5
  ndf_data:
    n_samples: 6000
    n_val_samples: 200
    shard_size: 500
    n_points: 1000
    n_query: 1500
    image_width: 320
    image_height: 240
  train_ndf:
    max_steps: 4800
    max_minutes: 720
    batch_size: 8
    n_points: 512
    n_query: 512
    lr: 0.001
    warmup_steps: 200
    final_lr_fraction: 0.05
    sdf_clip: 0.5
    sign_weight: 0.5
    sign_temperature: 0.02
    consistency_weight: 0.0
    view_weight: 0.0
    view_keep:
    - 0.5
    - 0.85
    canonical_weight: 0.5
    frame_weight: 1.0
    part_weight: 0.0
    part_clip: 1.5
    val_every: 500
    val_batches: 4
    checkpoint_every: 250
    snapshot_every: 1000
    log_every: 25
  keypoints:
    n_pairs: 50
    n_iters: 150
  evaluate:
    n_trials: 100
  ablation:
    n_trials: 30
  train_ebm:
    max_steps: 1000
    max_minutes: 25
    batch_size: 8
    lr: 0.001
    val_every: 50
    val_batches: 2
    log_every: 10
    grad_clip: 1.0
    keep_best: true
  train_pose_regression:
    n_samples: 4096
    n_val_samples: 512
    max_steps: 3000
    max_minutes: 30
    batch_size: 64
    lr: 0.001
    val_every: 250
    log_every: 25
scene:
  table:
    top_height: 1.0
    center:
    - 0.5
    - 0.0
    size:
    - 1.0
    - 1.2
    - 0.05
  cameras:
    focus:
    - 0.5
    - 0.0
    - 1.1
    distance: 0.9
    pitch_deg: -25.0
    yaws_deg:
    - 20.0
    - 160.0
    - 210.0
    - 330.0
    width: 640
    height: 480
    fov_deg: 60.0
    near: 0.05
    far: 4.0
  max_dist_from_mean: 0.2
  physics:
    time_step: 0.004166666666666667
    gravity: -9.81
    solver_iterations: 50
model:
  encoder_width: 64
  latent_dim: 128
  decoder_width: 128
  n_blocks: 5
  knn: 16
  normalize_scale: true
  normalize_latent: true
  edge_normalize: false
  vn_slope: 0.2
  init_gain: 1.0
  radial_input: false
  pooling: attention
  canonical_head: true
  frame_head: true
  canonical_descriptor_weight: 30.0
  part_head: 0
  part_descriptor_weight: 0.0
  part_offset: false
  input_scale: 10.0
seed: 0
data_root: data
params_file: null
categories:
- mug
- bowl
- bottle
- rack
- container
object_sets:
- mug
- bowl
- bottle
- rack
- container
- multi_rack
tasks:
  mug_on_rack:
    parent: rack
    child: mug
    parent_ndf: rack
    child_ndf: mug
  bowl_on_mug:
    parent: mug
    child: bowl
    parent_ndf: mug
    child_ndf: bowl
  bottle_in_container:
    parent: container
    child: bottle
    parent_ndf: container
    child_ndf: bottle
  mug_on_multi_rack:
    parent: multi_rack
    child: mug
    parent_ndf: rack
    child_ndf: mug
evaluation:
  poses:
  - upright
  - arbitrary
  - both_arbitrary
  methods:
  - rndf
  - rndf_ebm
  reference_methods:
  - oracle
  - patch_match
  trained_baselines:
  - pose_regression
objects:
  out_dir: data/objects
  val_fraction: 0.1
  test_fraction: 0.2
  widened_splits:
  - train
  - val
  corruption:
    fraction: 0.3
    splits:
    - train
    - val
    kinds:
    - faceted
    - open_bottom
    - open_rim
    - holes
    shell: 0.003
  import:
    mesh_scale: auto
    shell: 0.003
    coacd:
      threshold: 0.05
      max_convex_hull: 32
      resolution: 1000
      mcts_iterations: 100
sdf:
  out_dir: data/sdf
  near_sigmas:
  - 0.005
  - 0.02
ndf_data:
  out_dir: data/ndf_data
  n_cameras:
  - 1
  - 4
  camera_distance:
  - 0.6
  - 1.2
  camera_pitch_deg:
  - -70
  - -10
  upright_fraction: 0.5
  scale:
  - 0.8
  - 1.2
  anisotropic_fraction: 0.3
  anisotropic_spread: 0.15
  depth_noise_std: 0.0005
  position_jitter: 0.08

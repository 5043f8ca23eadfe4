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
optim:
  lr: 0.001
  max_steps: 4800
  warmup_steps: 200
  final_lr_fraction: 0.05
loss:
  clip: 0.5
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
  symmetry: axial
  seed: 0
category: bottle

# The paper's sizes (spec A1): ~200 instances, M = 200k SDF samples, ~100k training samples.
name: paper
objects: {n_train: 200, n_val: 50, n_test: 100, visual_segments: 64, collision_segments: 20}
sdf: {n_points: 200000, near_fraction: 0.5}
ndf_data: {n_samples: 100000, n_val_samples: 2000, shard_size: 1000, n_points: 1000, n_query: 1500, image_width: 640, image_height: 480}
train_ndf: {max_steps: 150000, max_minutes: 1440, batch_size: 16, n_points: 1000, n_query: 1500, lr: 0.0001, warmup_steps: 0, final_lr_fraction: 1.0, sdf_clip: 3.0, sign_weight: 0.0, sign_temperature: 0.02, consistency_weight: 0.0, view_weight: 0.0, view_keep: [0.5, 0.85], canonical_weight: 0.0, frame_weight: 0.0, part_weight: 0.0, part_clip: 1.5, val_every: 5000, val_batches: 20, checkpoint_every: 1000, snapshot_every: 10000, log_every: 100}
keypoints: {n_pairs: 100, n_iters: 650}
evaluate: {n_trials: 100}
ablation: {n_trials: 100}
train_ebm: {max_steps: 12000, max_minutes: 600, batch_size: 16, lr: 0.001, val_every: 250, val_batches: 8, log_every: 50, grad_clip: 1.0, keep_best: true}
train_pose_regression: {n_samples: 20000, n_val_samples: 2000, max_steps: 20000, max_minutes: 240, batch_size: 64, lr: 0.001, val_every: 1000, log_every: 100}

# Seconds per stage: for tests, CI and a first look.
name: quick
objects: {n_train: 4, n_val: 2, n_test: 2, visual_segments: 48, collision_segments: 16}
sdf: {n_points: 20000, near_fraction: 0.5}
ndf_data: {n_samples: 8, n_val_samples: 4, shard_size: 4, n_points: 512, n_query: 500, image_width: 160, image_height: 120}
train_ndf: {max_steps: 30, max_minutes: 5, batch_size: 4, n_points: 256, n_query: 256, lr: 0.001, warmup_steps: 5, final_lr_fraction: 0.1, sdf_clip: 0.5, sign_weight: 0.5, sign_temperature: 0.02, consistency_weight: 0.0, view_weight: 0.0, view_keep: [0.5, 0.85], canonical_weight: 0.0, frame_weight: 0.0, part_weight: 0.0, part_clip: 1.5, val_every: 15, val_batches: 1, checkpoint_every: 15, snapshot_every: 15, log_every: 5}
keypoints: {n_pairs: 2, n_iters: 10}
evaluate: {n_trials: 3}
ablation: {n_trials: 3}
train_ebm: {max_steps: 4, max_minutes: 2, batch_size: 2, lr: 0.001, val_every: 2, val_batches: 1, log_every: 1, grad_clip: 1.0, keep_best: true}
train_pose_regression: {n_samples: 16, n_val_samples: 8, max_steps: 4, max_minutes: 2, batch_size: 4, lr: 0.001, val_every: 2, log_every: 1}

# Sized for the 2-core CPU this project is developed on.
name: default
objects: {n_train: 40, n_val: 10, n_test: 50, visual_segments: 48, collision_segments: 16}
sdf: {n_points: 100000, near_fraction: 0.5}
ndf_data: {n_samples: 6000, n_val_samples: 200, shard_size: 500, n_points: 1000, n_query: 1500, image_width: 320, image_height: 240}
train_ndf: {max_steps: 4800, max_minutes: 720, batch_size: 8, n_points: 512, n_query: 512, lr: 0.001, warmup_steps: 200, final_lr_fraction: 0.05, sdf_clip: 0.5, sign_weight: 0.5, sign_temperature: 0.02, consistency_weight: 0.0, view_weight: 0.0, view_keep: [0.5, 0.85], canonical_weight: 0.5, frame_weight: 1.0, part_weight: 0.0, part_clip: 1.5, val_every: 500, val_batches: 4, checkpoint_every: 250, snapshot_every: 1000, log_every: 25}
keypoints: {n_pairs: 50, n_iters: 150}
evaluate: {n_trials: 100}
ablation: {n_trials: 30}     # per variant and pose; the aligned ones reuse the evaluate stage's localisations
train_ebm: {max_steps: 1000, max_minutes: 25, batch_size: 8, lr: 0.001, val_every: 50, val_batches: 2, log_every: 10, grad_clip: 1.0, keep_best: true}
train_pose_regression: {n_samples: 4096, n_val_samples: 512, max_steps: 3000, max_minutes: 30, batch_size: 64, lr: 0.001, val_every: 250, log_every: 25}

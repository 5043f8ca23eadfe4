# python -m pipelines.train_pose_regression task=mug_on_rack   (the Pose Regression baseline, R-NDF supp. A5.3;
# profile.train_pose_regression sizes the run; rndf/baselines/pose_regression.py)
defaults:
  - config
  - task: mug_on_rack
  # the settings dataclasses these nodes start from (rndf/config_store.py)
  - /schema/pose_regression@model_config
  - /schema/augment@augment
  - _self_

demos_dir: ${data_root}/demos/${task.name}
parent_checkpoint: models/ndf_${oc.select:task.parent.ndf,${task.parent.category}}.ckpt   # the frozen encoders of the embeddings
child_checkpoint: models/ndf_${oc.select:task.child.ndf,${task.child.category}}.ckpt
out_path: ${per_job:models/pose_regression_${task.name}.ckpt}   # multirun: in each job's output dir
run_dir: ${per_job:outputs/train_pose_regression/${task.name}}  # CSV logs; multirun: per job
threads: 2
trainer:                 # Lightning's Trainer (rndf.devices.trainer_settings)
  accelerator: auto      # auto (a CUDA GPU when there is one, else cpu), cpu, gpu
  devices: auto          # auto (one device, one process), N, or a list of GPU indices
  strategy: auto         # auto or ddp (N > 1 devices: N processes of the same command, gloo on the CPU)
  precision: 32-true     # 32-true, bf16-mixed, 16-mixed, 64-true
progress_bar: true       # Lightning's progress bar (steps, loss); the learning rate is logged per step
clouds_from: start       # demo clouds observed apart, moved to the placed poses (as build_targets)
# the regressor: rndf.baselines.pose_regression.PoseRegressionConfig (the paper's Table 4 sizes)
# the samples (rndf.baselines.pose_regression_train): the scene turned about the parent (this fraction
# about the vertical only, as the upright trials; the rest anywhere), the child seen apart from it
samples:
  upright_fraction: 0.5
  max_offset: 0.2          # metres: how far from its placed position the child is seen (z x 0.3)
  n_loss_points: 256       # child points of the Chamfer loss
# demo augmentation before the turns (rndf.data.ebm_samples.AugmentConfig): the encoders see
# model_config.n_points of each cloud
augment:
  n_child_points: ${model_config.n_points}

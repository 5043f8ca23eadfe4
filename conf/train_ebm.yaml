# python -m pipelines.train_ebm task=mug_on_rack      (spec A3; profile.train_ebm sizes the run)
defaults:
  - config
  - task: mug_on_rack
  - _self_

demos_dir: ${data_root}/demos/${task.name}
parent_checkpoint: models/ndf_${task.parent.category}.ckpt
child_checkpoint: models/ndf_${task.child.category}.ckpt
out_path: ${per_job:models/ebm_${task.name}.ckpt}   # multirun: in each job's output dir
run_dir: ${per_job:outputs/train_ebm/${task.name}}     # CSV logs; multirun: per job
threads: 2
trainer:                 # Lightning's Trainer (rndf.devices.trainer_settings)
  accelerator: auto      # auto (a CUDA GPU when there is one, else cpu), cpu, gpu
  devices: auto          # auto (one device, one process), N, or a list of GPU indices
  strategy: auto         # auto or ddp (N > 1 devices: N processes of the same command, gloo on the CPU)
  precision: 32-true     # 32-true, bf16-mixed, 16-mixed, 64-true
progress_bar: true       # Lightning's progress bar (steps, loss); the learning rate is logged per step
# a task's own run length (its ebm_training: block), x profile.train_ebm.max_steps and max_minutes
steps_scale: ${oc.select:task.ebm_training.steps_scale,1.0}
minutes_scale: ${oc.select:task.ebm_training.minutes_scale,1.0}
clouds_from: start              # demo clouds observed apart, moved to the placed poses (as build_targets)
# the energy and its refinement (rndf/models/ebm.py); changing any of these changes the checkpoint
ebm:
  hidden: 128
  features: 6
  n_points: 128                 # child points the energy sees (spec: 1000; CPU default)
  steps: 8                      # unrolled gradient steps (spec A3)
  step_gain_translation: 0.3    # initial step gains, learned (the spec's fixed 10 / 20 saturate
  step_gain_rotation: 30.0      #   the bounded steps for an energy of learned scale)
  max_step_translation: 0.02    # metres per step (tanh bound)
  max_step_rotation: 0.1        # radians per step
  dof: ${oc.select:task.ebm_training.dof,rigid}   # what the refinement moves: rigid | rotation (about the child centroid) | translation
# demo augmentation and the perturbation undone (rndf/data/ebm_samples.py)
augment:
  n_parent_points: 1000
  scale_spread: 0.1
  skew: 0.05
  occlusion_p: 0.5
  camera_distance: 1.0
  cut_p: 0.3
  cut_keep_min: 0.6
  noise_std: 0.002
  max_translation: ${oc.select:task.ebm_training.max_translation,0.05}
  max_rotation_deg: 15.0
  # a fraction of the samples perturbed hold_scale x less, so the energy also learns to hold the true pose
  hold_fraction: ${oc.select:task.ebm_training.hold_fraction,0.0}
  hold_scale: 0.1
# the training loss: Chamfer between refined and true child clouds (mean over the unrolled steps)
# + penetration_weight x mean depth of the refined child points inside the parent (parent NDF's
# SDF), counted from penetration_margin inside its surface (the NDF's own SDF error near it)
loss:
  penetration_weight: 0.0
  penetration_margin: 0.002

# python -m pipelines.train_ebm task=mug_on_rack      (spec A3; profile.train_ebm sizes the run)
defaults:
  - config
  - task: mug_on_rack
  # the settings dataclasses these nodes start from (rndf/config_store.py)
  - /schema/ebm@ebm
  - /schema/augment@augment
  - /schema/perturbation@perturbation
  - _self_

demos_dir: ${data_root}/demos/${task.name}
parent_checkpoint: models/ndf_${oc.select:task.parent.ndf,${task.parent.category}}.ckpt
child_checkpoint: models/ndf_${oc.select:task.child.ndf,${task.child.category}}.ckpt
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
# the energy and its refinement (rndf.models.ebm.EBMConfig; changing any of its keys changes the checkpoint)
ebm:
  dof: ${oc.select:task.ebm_training.dof,rigid}   # what the refinement moves (a task's ebm_training: block)
# demo augmentation (rndf.data.ebm_samples.AugmentConfig): the energy sees ebm.n_points of the child
augment:
  n_child_points: ${ebm.n_points}
# the perturbation the energy undoes (rndf.data.ebm_samples.PerturbationConfig); a task's
# ebm_training: block may narrow it, and perturb a fraction of the samples hold_scale x less so
# that the energy also learns to hold the true pose
perturbation:
  max_translation: ${oc.select:task.ebm_training.max_translation,0.05}
  hold_fraction: ${oc.select:task.ebm_training.hold_fraction,0.0}
# the training loss: Chamfer between refined and true child clouds (mean over the unrolled steps)
# + penetration_weight x mean depth of the refined child points inside the parent (parent NDF's
# SDF), counted from penetration_margin inside its surface (the NDF's own SDF error near it)
loss:
  penetration_weight: 0.0
  penetration_margin: 0.002

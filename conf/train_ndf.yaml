# python -m pipelines.train_ndf category=mug [model=paper profile=paper]
defaults:
  - config
  - category: mug
  - release_phases   # conf/release_phases.yaml: the release recipe's phases per category
  - _self_

data_dir: ${ndf_data.out_dir}/${category.name}
run_dir: ${per_job:outputs/train_ndf/${category.name}}   # Lightning checkpoints (resume) and CSV logs; multirun: per job
release_path: ${per_job:models/ndf_${category.name}.ckpt}   # multirun: in each job's output dir
resume: true    # continue from run_dir/checkpoints/last.ckpt when it exists
init_from: null # a release checkpoint to fine-tune from (same category and model); ignored on resume
threads: 2
trainer:                 # Lightning's Trainer (rndf.devices.trainer_settings)
  accelerator: auto      # auto (a CUDA GPU when there is one, else cpu), cpu, gpu
  devices: auto          # auto (one device, one process), N, or a list of GPU indices
  strategy: auto         # auto or ddp (N > 1 devices: N processes of the same command, gloo on the CPU)
  precision: 32-true     # 32-true, bf16-mixed, 16-mixed, 64-true
progress_bar: true       # Lightning's progress bar (steps, loss); the learning rate is logged per step
# single: one run of profile.train_ndf (the default profile); release: the phases of
# release_phases.<category> in order (conf/release_phases.yaml; hours per category)
recipe: single
phases: ${oc.select:release_phases.${category.name},[]}
# recipe=release: the time cap of each phase (x train_steps_scale), counted from its run's first step
# (a warm restart carries its run's minutes on); a phase stopped short of its steps is an error
phase_max_minutes: 600

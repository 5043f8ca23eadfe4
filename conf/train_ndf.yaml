# python -m pipelines.train_ndf category=mug [ndf=label_free] [model=paper profile=paper]
defaults:
  - config
  - category: mug
  - ndf: ${category}   # conf/ndf/<category>.yaml: the category's release NDF (its part head, if any)
  - _self_

data_dir: ${ndf_data.out_dir}/${category.name}
run_dir: ${per_job:outputs/train_ndf/${category.name}}   # Lightning checkpoints (resume) and CSV logs; multirun: per job
release_path: ${per_job:models/ndf_${category.name}.ckpt}   # multirun: in each job's output dir
resume: true    # continue from run_dir/checkpoints/last.ckpt when it exists (a run of another config is refused)
init_from: null # a release checkpoint to fine-tune from (same category and model); ignored on resume
threads: 2
trainer:                 # Lightning's Trainer (rndf.devices.trainer_settings)
  accelerator: auto      # auto (a CUDA GPU when there is one, else cpu), cpu, gpu
  devices: auto          # auto (one device, one process), N, or a list of GPU indices
  strategy: auto         # auto or ddp (N > 1 devices: N processes of the same command, gloo on the CPU)
  precision: 32-true     # 32-true, bf16-mixed, 16-mixed, 64-true
progress_bar: true       # Lightning's progress bar (steps, loss); the learning rate is logged per step

# python -m pipelines.train_ndf category=mug [model=paper profile=paper]
defaults:
  - config
  - category: mug
  - _self_

data_dir: ${ndf_data.out_dir}/${category.name}
run_dir: outputs/train_ndf/${category.name}   # Lightning checkpoints (resume) and CSV logs
release_path: models/ndf_${category.name}.ckpt
resume: true    # continue from run_dir/checkpoints/last.ckpt when it exists
init_from: null # a release checkpoint to fine-tune from (same category and model); ignored on resume
threads: 2
# single: one run of profile.train_ndf (the default profile: under an hour per category on 2 cores);
# release: the phases of release_phases.<category> in order (conf/config.yaml; hours per category)
recipe: single
phases: ${oc.select:release_phases.${category.name},[]}
phase_max_minutes: 600   # recipe=release: each phase's time cap (x train_steps_scale); its steps decide

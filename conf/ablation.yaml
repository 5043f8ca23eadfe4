# python -m pipelines.ablation task=mug_on_rack [n_trials=20]   (the paper's Fig. 5a, per task)
defaults:
  - config
  - task: mug_on_rack
  - _self_

out_dir: metrics/ablation/${task.name}
poses: [upright, arbitrary]
n_trials: ${profile.ablation.n_trials}   # the default profile: 30 (CPU time of the variants that localise)
eval_seed: 123
eval_overrides: []    # more evaluate overrides for every run, last: e.g. "eval_overrides=['eval.threads=1']"
# each variant: build_targets overrides (null, or the task's release construction: the release
# targets models/targets_<task>.pt) and the evaluation method
variants:
  one_demo: {targets: {n_demos: 1, rounds: 0}, method: rndf}
  demos_unaligned: {targets: {rounds: 0, alignment: keypoints}, method: rndf}
  demos_aligned: {targets: {rounds: 3, alignment: rounds}, method: rndf}
  demos_aligned_ebm: {targets: {rounds: 3, alignment: rounds}, method: rndf_ebm}
# each (targets, pose) is localised once: a later variant with the same targets reuses the run; the release
# targets' localisations are the evaluation matrix's R-NDF cells of the same trials ({pose} filled in)
release_localisations: metrics/matrix/${task.name}/{pose}/rndf

# python -m pipelines.build_targets task=mug_on_rack
defaults:
  - config
  - task: mug_on_rack
  - /schema/localize@localize   # the alignment's localisations (rndf.inference.relation.LocalizeSettings: its defaults)
  - _self_

demos_dir: ${data_root}/demos/${task.name}
parent_checkpoint: models/ndf_${oc.select:task.parent.ndf,${task.parent.category}}.ckpt
child_checkpoint: models/ndf_${oc.select:task.child.ndf,${task.child.category}}.ckpt
out_path: models/targets_${task.name}.pt
n_query: 500
query_std: 0.02          # metres; the spec's real-world values are 0.015-0.025
# rounds and alignment: the task's own choice when its config has `targets:` (conf/task/<task>.yaml)
rounds: ${oc.select:task.targets.rounds,3}   # Q, alternating-minimisation rounds across demos (0: the labelled demo alone)
n_demos: null            # use the first n demos (ablation: 1); null = all
alignment: ${oc.select:task.targets.alignment,rounds}   # rounds (spec A6) | keypoints (each demo's own x_AB, averaged; rounds=0)
align_on: parent         # parent (spec A6: X localised on each demo's parent) | both (parent and child at once)
clouds_from: start       # start (observed apart, moved to the placed poses: as at test time) | final (as observed placed)
attach_only: false       # true: add the query distances and frames to targets at out_path built before they existed (no re-alignment)
threads: 2
record: false            # Rerun .rrd of the alignment (demos, query set per round, losses)
record_path: recordings/targets_${task.name}.rrd

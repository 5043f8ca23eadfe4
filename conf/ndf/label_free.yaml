# @package _global_
# An NDF from meshes alone: the SDF, inside/outside, canonical-coordinate and frame terms, no part
# head (which needs each training instance's semantic frames). The bowl, bottle and rack releases
# are trained so; `pipelines.train_ndf category=mug ndf=label_free` is the mug without annotations
# (docs/ndf.md, "Release checkpoints").
model:
  part_head: 0
  part_offset: false
  part_descriptor_weight: 0.0
profile:
  train_ndf:
    part_weight: 0.0

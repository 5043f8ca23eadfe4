name: bottle
generator:
  radius: [0.022, 0.042]
  body_height: [0.09, 0.17]
  shoulder_height: [0.015, 0.05]
  neck_ratio: [0.3, 0.5]          # neck radius / body radius
  neck_height: [0.015, 0.04]
  lip: [0.001, 0.003]
  punt: [0.0, 0.0]                # depth of a recessed base (0: flat)
  cap_height: [0.0, 0.0]          # a cap over the neck this tall (0: none)
# The train and val splits' ranges (objects.widened_splits), replacing those above: squat to
# tall, long and short necks, about two thirds with a punt and two thirds with a cap
widened:
  radius: [0.020, 0.042]
  body_height: [0.08, 0.19]
  shoulder_height: [0.010, 0.060]
  neck_ratio: [0.25, 0.55]
  neck_height: [0.010, 0.060]
  lip: [0.001, 0.004]
  punt: [-0.010, 0.020]           # <= 0: a flat base (a third of the draws)
  cap_height: [-0.010, 0.020]     # <= 0: no cap (a third of the draws)
density: 500.0
import_height: [0.15, 0.24]   # metres: the heights of real ones (objects.import.mesh_scale: auto keeps a true size near it; null rescales into it)
# What of a query's canonical coordinates a rotation-equivariant model can know (the NDF's
# canonical-coordinate loss; docs/ndf.md, "Model"): none = all three, axial = (radius, height),
# box = (|x|, |y|, z), box_long = box with x the longer horizontal side
canonical_symmetry: axial
# the semantic frames an NDF part head learns the offsets to (conf/ndf/<c>.yaml), as the gate measures them
part_frames: [top, bottom]

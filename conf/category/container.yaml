# Reference containers: base 0.13-0.35 x 0.1-0.3, walls 0.04-0.14 high, 2.5-5 mm thick, 0-15 deg out.
name: container
generator:
  length: [0.13, 0.35]
  width: [0.10, 0.30]
  wall_height: [0.04, 0.14]
  wall: [0.0025, 0.005]
  floor: [0.003, 0.006]
  wall_tilt_deg: [0.0, 15.0]
  round: [0.0, 0.0]              # >= 0.5: a round (elliptic) bin, not a box; [0, 1]: half of each
# The train and val splits' ranges (objects.widened_splits), replacing those above: lower and
# higher, thinner and thicker walls, more lean, half of them round bins
widened:
  length: [0.12, 0.36]
  width: [0.10, 0.30]
  wall_height: [0.035, 0.15]
  wall: [0.002, 0.007]
  floor: [0.003, 0.008]
  wall_tilt_deg: [0.0, 20.0]
  round: [0.0, 1.0]
density: 700.0
import_height: [0.05, 0.14]   # metres: the heights of real ones (objects.import.mesh_scale: auto keeps a true size near it; null rescales into it)
# What of a query's canonical coordinates a rotation-equivariant model can know (the NDF's
# canonical-coordinate loss; docs/ndf.md, "Model"): none = all three, axial = (radius, height),
# box = (|x|, |y|, z), box_long = box with x the longer horizontal side
canonical_symmetry: box
# the semantic frames an NDF part head learns the offsets to (conf/ndf/<c>.yaml), as the gate measures them
part_frames: [floor]

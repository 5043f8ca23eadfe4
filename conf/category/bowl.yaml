name: bowl
generator:
  radius: [0.055, 0.095]          # rim radius
  depth_ratio: [0.45, 0.8]        # height / rim radius
  foot_ratio: [0.3, 0.55]         # foot radius / rim radius
  wall: [0.003, 0.006]            # normal to the surface
  curvature: [0.45, 0.9]          # exponent of the wall profile r(z)
  foot_height: [0.0, 0.0]        # a foot ring this tall under the bowl (0: none)
# The train and val splits' ranges (objects.widened_splits), replacing those above: shallow to
# deep, narrow to wide feet (near-straight walls), rounded to conical, about two thirds on a foot ring
widened:
  radius: [0.050, 0.100]
  depth_ratio: [0.35, 0.85]
  foot_ratio: [0.3, 0.8]
  wall: [0.0025, 0.007]
  curvature: [0.4, 1.0]
  foot_height: [-0.006, 0.012]    # <= 0: no foot ring (a third of the draws)
density: 600.0
import_height: [0.045, 0.075]   # metres: the heights of real ones (objects.import.mesh_scale: auto keeps a true size near it; null rescales into it)
# What of a query's canonical coordinates a rotation-equivariant model can know (the NDF's
# canonical-coordinate loss; docs/ndf.md, "Model"): none = all three, axial = (radius, height),
# box = (|x|, |y|, z), box_long = box with x the longer horizontal side
canonical_symmetry: axial
# the semantic frames an NDF part head learns the offsets to (conf/ndf/<c>.yaml), as the gate measures them
part_frames: [rim, bottom]

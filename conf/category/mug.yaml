# Procedural mug: tapered cup with a D-shaped handle; ranges are [low, high] in metres unless noted.
name: mug
generator:
  height: [0.075, 0.125]
  radius_top: [0.032, 0.052]
  bottom_ratio: [0.78, 1.05]      # bottom radius / top radius
  wall: [0.003, 0.007]
  bottom: [0.004, 0.010]
  handle_reach: [0.024, 0.040]    # centre-line reach beyond the wall
  handle_half_height: [0.022, 0.036]
  handle_radius: [0.004, 0.007]
  handle_height: [0.1, 0.9]       # fraction of the free vertical span
  handle_squareness: [2.0, 2.0]   # superellipse exponent of the handle's centre line: 2 = a D, 4-6 = square-ish
  base_recess: [0.0, 0.0]         # depth of a recessed underside inside a foot ring (capped 2 mm short of the bottom)
  foot_width: [0.0, 0.0]          # radial width of that foot ring (0: a flat base)
# The train and val splits' ranges (objects.widened_splits), replacing those above: low and tall,
# narrow and wide cups, flared and straight walls, thick and thin, handles from D-shaped to
# square-ish anywhere up the wall, and about two thirds on a foot ring around a recessed base
widened:
  height: [0.065, 0.135]
  radius_top: [0.030, 0.060]
  bottom_ratio: [0.75, 1.08]
  wall: [0.0025, 0.008]
  bottom: [0.004, 0.012]
  handle_reach: [0.022, 0.044]
  handle_half_height: [0.018, 0.036]
  handle_radius: [0.0035, 0.0075]
  handle_height: [0.05, 0.95]
  handle_squareness: [2.0, 6.0]
  base_recess: [-0.003, 0.006]    # <= 0: a flat base (a third of the draws)
  foot_width: [0.003, 0.012]
density: 600.0                    # kg/m^3, for dynamic bodies
import_height: [0.08, 0.12]   # metres: the heights of real ones (objects.import.mesh_scale: auto keeps a true size near it; null rescales into it)
# What of a query's canonical coordinates a rotation-equivariant model can know (the NDF's
# canonical-coordinate loss; docs/ndf.md, "Model"): none = all three, axial = (radius, height),
# box = (|x|, |y|, z), box_long = box with x the longer horizontal side
canonical_symmetry: none
# the semantic frames an NDF part head learns the offsets to (conf/ndf/<c>.yaml), as the gate measures them
part_frames: [handle, rim, bottom]

# Reference racks: pole radius 0.0125-0.025, length 0.2-0.3; one peg (easy set), radius
# 0.00575-0.0125, length 0.1-0.15, tilted 40-50 degrees from vertical at 0.5-0.6 of the pole.
# Pegs here are thinner (4-7 mm) so that every procedural mug fits: its handle hole is 17-36 mm
# wide, and a 25 mm peg through a 25 mm hole interpenetrates (measured on the oracle relation).
name: rack
generator:
  base_radius: [0.07, 0.11]
  base_thickness: [0.01, 0.02]
  pole_radius: [0.0125, 0.025]
  pole_length: [0.2, 0.3]
  peg_radius: [0.004, 0.007]
  peg_length: [0.1, 0.15]
  peg_tilt_deg: [40.0, 50.0]
  peg_height: [0.5, 0.6]          # fraction of the pole length
# The train and val splits' ranges (objects.widened_splits): racks of one to three pegs spread
# around the pole (each at its own height), so that the rack's NDF also describes the racks of
# several pegs (conf/category/multi_rack.yaml); the test split keeps the one-peg racks above
widened:
  peg_height: [0.45, 0.8]
  n_pegs: [1, 3]
  peg_azimuth_jitter_deg: [-15.0, 15.0]
density: 800.0
import_height: [0.25, 0.33]   # metres: the heights of real ones (objects.import.mesh_scale: auto keeps a true size near it; null rescales into it)
# What of a query's canonical coordinates a rotation-equivariant model can know (the NDF's
# canonical-coordinate loss; docs/ndf.md, "Model"): none = all three, axial = (radius, height),
# box = (|x|, |y|, z), box_long = box with x the longer horizontal side
canonical_symmetry: none
# the semantic frames an NDF part head learns the offsets to (conf/ndf/<c>.yaml), as the gate measures them
part_frames: [peg_base, peg_tip]

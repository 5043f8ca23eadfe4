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
density: 800.0
import_height: [0.25, 0.33]   # metres; user meshes without mesh_scale are rescaled to a height in this range

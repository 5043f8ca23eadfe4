# Racks with two or three pegs spread evenly around the pole (rndf.objects.generators.make_rack),
# for the task with several valid placements (mug_on_multi_rack). The ranges are the rack's, each
# peg at its own height; the rack's NDF describes them (the task says so: `parent.ndf`), so this set has
# objects only: no SDF, NDF data or NDF of its own.
name: multi_rack
generator:
  base_radius: [0.07, 0.11]
  base_thickness: [0.01, 0.02]
  pole_radius: [0.0125, 0.025]
  pole_length: [0.25, 0.3]
  peg_radius: [0.004, 0.007]
  peg_length: [0.1, 0.15]
  peg_tilt_deg: [40.0, 50.0]
  peg_height: [0.45, 0.8]          # fraction of the pole length, each peg
  n_pegs: [2, 3]
  peg_azimuth_jitter_deg: [-15.0, 15.0]   # off the even spread (360 / n_pegs), each peg but the first
widened: {}
density: 800.0
import_height: [0.25, 0.33]
canonical_symmetry: none
part_frames: [peg_base, peg_tip]

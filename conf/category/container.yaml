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
density: 700.0
import_height: [0.05, 0.14]   # metres; user meshes without mesh_scale are rescaled to a height in this range

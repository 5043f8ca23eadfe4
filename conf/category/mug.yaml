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
density: 600.0                    # kg/m^3, for dynamic bodies
import_height: [0.08, 0.12]   # metres; user meshes without mesh_scale are rescaled to a height in this range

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
density: 500.0
import_height: [0.15, 0.24]   # metres; user meshes without mesh_scale are rescaled to a height in this range

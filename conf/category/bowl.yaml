name: bowl
generator:
  radius: [0.055, 0.095]          # rim radius
  depth_ratio: [0.45, 0.8]        # height / rim radius
  foot_ratio: [0.3, 0.55]         # foot radius / rim radius
  wall: [0.003, 0.006]            # normal to the surface
  curvature: [0.45, 0.9]          # exponent of the wall profile r(z)
  foot_height: [0.0, 0.0]        # a foot ring this tall under the bowl (0: none)
density: 600.0
import_height: [0.045, 0.075]   # metres; user meshes without mesh_scale are rescaled to a height in this range

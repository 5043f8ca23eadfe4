# python -m pipelines.make_objects category=mug [out_dir=DIR] [n=5] [seed=S] [source_dir=MESHES up_axis=y]
defaults:
  - config
  - category: mug
  - _self_

out_dir: ${objects.out_dir}
n: null            # total instances (split by objects.val_fraction / test_fraction); null = the profile's split sizes
source_dir: null   # a directory of user meshes (.obj/.stl/.ply/.off/.glb) instead of the generator
up_axis: z         # up axis of the user meshes: x, y, z, -x, -y or -z (ShapeNet is y)
mesh_scale: ${objects.import.mesh_scale}   # metres per mesh unit, auto or null (conf/config.yaml objects.import)

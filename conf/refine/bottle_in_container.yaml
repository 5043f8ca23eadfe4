# @package eval.refine
# bottle_in_container's test-time refinement (eval.method=rndf_ebm), merged into eval.refine: the
# energy turning the bottle only, 0.01 rad per step, chosen on 30 train trials (seed 7, upright):
# every setting that moves the bottle pushes it into the floor no camera sees (docs/ebm.md,
# "At evaluation")
dof: rotation
max_step_rotation: 0.01

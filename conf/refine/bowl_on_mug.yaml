# @package eval.refine
# bowl_on_mug's test-time refinement (eval.method=rndf_ebm), merged into eval.refine
# eval.method=rndf_ebm: that energy, 0.01 rad per step: on 30 train trials (seed 7, upright, after
# the registration) R-NDF 93 % -> 93 %, orientation error 3.5 -> 2.6 degrees; the rigid release
# energy of 5 cm / 15 degree perturbations lost at every setting (47-70 %)
dof: rotation
max_step_rotation: 0.01

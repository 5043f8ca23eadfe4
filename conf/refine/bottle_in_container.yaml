# @package eval.refine
# bottle_in_container's test-time refinement (eval.method=rndf_ebm), merged into eval.refine
# eval.method=rndf_ebm: the release energy turning the bottle only, 0.01 rad per step: on 30 train
# trials (seed 7, upright) R-NDF 90 % -> 90 %; every setting that moves it loses (73-77 %: pushed into
# the floor no camera sees; docs/figures.md, "Eleventh session")
dof: rotation
max_step_rotation: 0.01

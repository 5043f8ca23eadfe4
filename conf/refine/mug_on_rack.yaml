# @package eval.refine
# mug_on_rack's test-time refinement (eval.method=rndf_ebm), merged into eval.refine: the energy's
# steps bounded to 1 mm and 0.005 rad, chosen among trust regions and the trained bounds on 30 train
# trials (seed 7, upright and arbitrary, at the defaults; docs/ebm.md, "At evaluation")
dof: rigid
max_step_translation: 0.001
max_step_rotation: 0.005

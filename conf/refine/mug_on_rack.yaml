# @package eval.refine
# mug_on_rack's test-time refinement (eval.method=rndf_ebm), merged into eval.refine
# eval.method=rndf_ebm: the release energy's steps bounded to 5 mm and 0.02 rad (its trained bounds,
# 2 cm and 0.1 rad, overshoot): on 30 train trials (seed 7, upright, after the registration) R-NDF
# 83 % -> 100 % (trained bounds 93 %, 2 mm / 0.01 rad 87 %, rotation only 73 %; docs/figures.md, "Eleventh session")
dof: rigid
max_step_translation: 0.005
max_step_rotation: 0.02

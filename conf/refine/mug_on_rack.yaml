# @package eval.refine
# mug_on_rack's test-time refinement (eval.method=rndf_ebm), merged into eval.refine
# eval.method=rndf_ebm: the energy's steps bounded to 1 mm and 0.005 rad: with the release NDFs and
# the energy trained on them, on 30 train trials (seed 7, at the defaults) each way, R-NDF -> R-NDF + EBM
# upright 93 -> 100 %, arbitrary 90 -> 90 % (5 mm / 0.02 rad, the first release's choice: 93 -> 93 %,
# 90 -> 87 %; 2 mm / 0.01 rad and the trained bounds at gain 0.25 the same; docs/figures.md,
# "Twenty-fourth session", and "Eleventh session" for the first release's sweep)
dof: rigid
max_step_translation: 0.001
max_step_rotation: 0.005

# Stack a bowl upright on a mug's rim.
name: bowl_on_mug
parent: {category: mug, mesh_dir: null}
child: {category: bowl, mesh_dir: null}
relation: {kind: rest_on, parent_frame: rim, child_frame: bottom, clearance: 0.001}
success: {settle_steps: 480, flip_steps: 240, upright_deg: 15.0, contact_margin: 0.002, lift: 0.3, placement: within_rim}
# R-NDF's query frames registered by the demos' patches (eval.local_registration), chosen on 20
# train trials (seed 7, upright and arbitrary; docs/relational.md, "Local registration of the query frames")
local_registration: true
# the relation energy (pipelines.train_ebm): trained to turn the bowl only (a bowl's error after the
# registration is its tilt), the child perturbed by up to 1 cm (left to the registration) and 15
# degrees; 0.45 x profile.train_ebm.max_steps (450 in the default profile), up to 3.6 x its
# max_minutes (docs/ebm.md, "Training")
ebm_training: {dof: rotation, max_translation: 0.01, steps_scale: 0.45, minutes_scale: 3.6}
# the robot (eval.execution=robot): the demos grasp the bowl's wall 1 cm below its rim at four places,
# the hand pointing down, its pads tilted with the wall by up to 15 degrees; it places from 8 cm
# above (rndf.robot.grasp.GraspRule)
grasp: {kind: rim_pinch, frame: rim, depth: 0.01, azimuths_deg: [0.0, 90.0, 180.0, 270.0], approach: up, approach_distance: 0.08}

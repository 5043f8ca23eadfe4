# Stand a bottle upright on a container's floor.
name: bottle_in_container
parent: {category: container, mesh_dir: null}
child: {category: bottle, mesh_dir: null}
relation: {kind: rest_on, parent_frame: floor, child_frame: bottom, clearance: 0.001}
success: {settle_steps: 480, flip_steps: 240, upright_deg: 15.0, contact_margin: 0.002, lift: 0.3, placement: inside}
# targets from each demo's own x_AB, averaged (no alignment rounds), chosen on 10 train trials
# (seed 7): the 3 alignment rounds drift the query set off the bottle's bottom (docs/relational.md,
# "Targets")
targets: {alignment: keypoints, rounds: 0}
# no local registration of the query frames (chosen on 20 train trials, seed 7, upright): the
# container's patches are its flat floor, which fixes no horizontal position (docs/relational.md)
local_registration: false
# the robot (eval.execution=robot): the demos grasp the bottle across its neck (or cap) 1.2 cm below
# the top, the hand pointing down; it places from 8 cm above (rndf.robot.grasp.GraspRule)
grasp: {kind: axis_pinch, frame: top, depth: 0.012, azimuths_deg: [0.0, 90.0], approach: up, approach_distance: 0.08}

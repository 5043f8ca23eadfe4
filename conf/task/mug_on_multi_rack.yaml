# Hang a mug by its handle on any peg of a rack with two or three (conf/category/multi_rack.yaml):
# several valid placements. The demos hang it on the first peg; the rack's NDF describes these racks.
name: mug_on_multi_rack
parent: {category: multi_rack, ndf: rack, mesh_dir: null}
child: {category: mug, mesh_dir: null}
relation:
  kind: hang
  parent_base_frame: peg_base
  parent_frame: peg_tip
  child_frame: handle
  along: [0.45, 0.7]
success: {settle_steps: 480, flip_steps: 240, upright_deg: null, contact_margin: 0.002, lift: 0.3, placement: on_one_peg}
local_registration: true
# targets from each demo's own x_AB, averaged (no alignment rounds): the rounds localise the query set
# on each demo's rack, whose other pegs look alike, and put it on another peg in some demos (child
# descriptors then averaged over different places; chosen on 10 val trials, upright)
targets: {alignment: keypoints, rounds: 0}
# several placements (eval.candidates): the rack's frame init also turned by 90, 180 and 270 degrees
# about the rack's predicted up axis, the 3 best distinct minima kept; the best is executed
candidates: {k: 3, spin_deg: [90.0, 180.0, 270.0]}
# the robot (eval.execution=robot): as mug_on_rack, placing off the chosen peg along its axis
grasp: {kind: rim_pinch, frame: rim, depth: 0.015, azimuths_deg: [180.0, 90.0, 270.0], approach: parent_axis, approach_distance: 0.12}

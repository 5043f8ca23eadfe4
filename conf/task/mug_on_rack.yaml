# Hang a mug by its handle on the rack's peg (on_one_peg: the test racks have one; the train and
# val racks one to three, conf/category/rack.yaml, and any of them holds the mug).
name: mug_on_rack
parent: {category: rack, mesh_dir: null}
child: {category: mug, mesh_dir: null}
relation:
  kind: hang
  parent_base_frame: peg_base
  parent_frame: peg_tip
  child_frame: handle          # the handle hole's centre; its axis is the hole's normal
  along: [0.45, 0.7]
success: {settle_steps: 480, flip_steps: 240, upright_deg: null, contact_margin: 0.002, lift: 0.3, placement: on_one_peg}
# R-NDF's query frames registered by the demos' patches (eval.local_registration), chosen on 20
# train trials (seed 7, arbitrary; docs/relational.md, "Local registration of the query frames")
local_registration: true
# the robot (eval.execution=robot): the demos grasp the mug's wall 1.5 cm below the rim, on the side
# away from the handle or beside it (three grasps), the hand pointing down; it places off the peg along the peg's axis, from 12 cm
# (rndf.robot.grasp.GraspRule)
grasp: {kind: rim_pinch, frame: rim, depth: 0.015, azimuths_deg: [180.0, 90.0, 270.0], approach: parent_axis, approach_distance: 0.12}

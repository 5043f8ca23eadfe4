# Stack a bowl upright on a mug's rim.
name: bowl_on_mug
parent: {category: mug, mesh_dir: null}
child: {category: bowl, mesh_dir: null}
relation: {kind: rest_on, parent_frame: rim, child_frame: bottom, clearance: 0.001}
success: {settle_steps: 480, flip_steps: 240, upright_deg: 15.0, contact_margin: 0.002, lift: 0.3}

# Stand a bottle upright on a container's floor.
name: bottle_in_container
parent: {category: container, mesh_dir: null}
child: {category: bottle, mesh_dir: null}
relation: {kind: rest_on, parent_frame: floor, child_frame: bottom, clearance: 0.001}
success: {settle_steps: 480, flip_steps: 240, upright_deg: 15.0, contact_margin: 0.002, lift: 0.3}

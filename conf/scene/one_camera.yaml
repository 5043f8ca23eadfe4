# The reference scene seen by one of its cameras (the paper's supplementary A9): each object is a
# partial cloud. `scene.cameras.yaws_deg` picks the camera (the reference four: 20, 160, 210, 330).
defaults:
  - reference
  - _self_

cameras:
  yaws_deg: [20.0]

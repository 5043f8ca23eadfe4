# The reference sizes (the NDF paper's architecture): descriptors of 2049 dimensions, the
# defaults of rndf.models.ndf.NDFConfig.
defaults:
  - /schema/ndf@_here_
  - _self_

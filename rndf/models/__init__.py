"""Neural Descriptor Fields and their checkpoints."""

from rndf.models.checkpoint import load_ndf, read_checkpoint, save_ndf
from rndf.models.ndf import NDF, NDFConfig

__all__ = ["NDF", "NDFConfig", "load_ndf", "read_checkpoint", "save_ndf"]

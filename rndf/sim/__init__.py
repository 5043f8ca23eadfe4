"""PyBullet scenes: table, objects, cameras, segmented point clouds, fixed-step physics."""

from rndf.sim.cameras import Camera, DepthViews, cameras_from_config, random_cameras
from rndf.sim.scene import Scene

__all__ = ["Camera", "DepthViews", "Scene", "cameras_from_config", "random_cameras"]

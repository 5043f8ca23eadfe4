"""The Franka Panda in the simulated scene: kinematics, collision-free planning (OMPL), execution."""

from rndf.robot.execute import Rollout, follow, grip
from rndf.robot.panda import Panda, RobotSettings, Unreachable
from rndf.robot.planner import PlanningFailed, densify, path_is_free, plan_joint_path

__all__ = ["Panda", "RobotSettings", "Unreachable", "PlanningFailed", "plan_joint_path", "path_is_free", "densify",
           "follow", "grip", "Rollout"]

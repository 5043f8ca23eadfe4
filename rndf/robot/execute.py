"""Running the Panda in the physics: joint trajectories in position control, the fingers opened
and closed, every physics step recorded.

A trajectory is the planned path densified so that no joint moves faster than
`RobotSettings.max_joint_speed`, one target per physics step for PyBullet's position controller
(the URDF's effort limits as its forces); the arm then settles at the last target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from rndf.robot.panda import ARM_JOINTS, FINGER_JOINTS, FINGER_OPEN, Panda
from rndf.robot.planner import densify

FINGER_FORCE = 40.0             # newtons per finger (the Panda hand's continuous force is 70 N)
SETTLE_STEPS = 240              # physics steps allowed to reach the last target
SETTLE_TOLERANCE = 0.005        # radians, every joint


@dataclass
class Rollout:
    """Every physics step of a motion: the arm's joints (T, 7) and the finger opening (T,)."""
    joints: list = field(default_factory=list)
    fingers: list = field(default_factory=list)

    def record(self, panda: Panda) -> None:
        self.joints.append(panda.joints())
        self.fingers.append(panda.fingers())

    def extend(self, other: "Rollout") -> None:
        self.joints += other.joints
        self.fingers += other.fingers


def _efforts(panda: Panda, joints) -> list[float]:
    return [float(p.getJointInfo(panda.body, j, physicsClientId=panda.client)[10]) for j in joints]


def follow(panda: Panda, waypoints: np.ndarray, hold_fingers: float | None = None,
           settle_steps: int | None = None) -> tuple[Rollout, bool]:
    """Drive the arm along `waypoints` (K, 7); the fingers hold their target meanwhile (a grasp
    keeps squeezing). Returns the rollout and whether the arm settled at the last waypoint.
    `settle_steps`: hold the last target exactly this many steps (None: until settled, at most
    SETTLE_STEPS)."""
    dt = float(p.getPhysicsEngineParameters(physicsClientId=panda.client)["fixedTimeStep"])
    targets = densify(np.asarray(waypoints, float), panda.s.max_joint_speed * dt)
    forces = _efforts(panda, ARM_JOINTS)
    out = Rollout()
    settle = SETTLE_STEPS if settle_steps is None else int(settle_steps)
    for q in list(targets) + [targets[-1]] * settle:
        p.setJointMotorControlArray(panda.body, list(ARM_JOINTS), p.POSITION_CONTROL, targetPositions=q.tolist(),
                                    forces=forces, physicsClientId=panda.client)
        if hold_fingers is not None:
            _finger_targets(panda, hold_fingers)
        p.stepSimulation(physicsClientId=panda.client)
        out.record(panda)
        if settle_steps is None and np.array_equal(q, targets[-1]) and np.abs(panda.joints() - q).max() < SETTLE_TOLERANCE:
            return out, True
    return out, bool(np.abs(panda.joints() - targets[-1]).max() < SETTLE_TOLERANCE)


def _finger_targets(panda: Panda, opening: float) -> None:
    p.setJointMotorControlArray(panda.body, list(FINGER_JOINTS), p.POSITION_CONTROL,
                                targetPositions=[float(opening)] * 2, forces=[FINGER_FORCE] * 2,
                                physicsClientId=panda.client)


def grip(panda: Panda, close: bool, steps: int = 120) -> Rollout:
    """Close the fingers (until the object stops them) or open them, the arm holding still."""
    target = 0.0 if close else FINGER_OPEN
    hold = panda.joints()
    forces = _efforts(panda, ARM_JOINTS)
    out = Rollout()
    for _ in range(steps):
        p.setJointMotorControlArray(panda.body, list(ARM_JOINTS), p.POSITION_CONTROL, targetPositions=hold.tolist(),
                                    forces=forces, physicsClientId=panda.client)
        _finger_targets(panda, target)
        p.stepSimulation(physicsClientId=panda.client)
        out.record(panda)
    return out

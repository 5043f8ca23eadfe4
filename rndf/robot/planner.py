"""Collision-free joint paths for the Panda: OMPL's RRT-Connect in the arm's 7-D joint space,
every motion checked at `RobotSettings.resolution` against the scene's bodies, then shortcut by
OMPL's path simplifier for a fixed number of steps.

OMPL (ompl.kavrakilab.org, its Python bindings on PyPI) rather than pybullet-planning or mplib:
it is the planning library the others build on, with maintained planners, and it needs no model
of the robot besides the validity check, which here is PyBullet's own collision query on the
scene. OMPL seeds every random generator from one process-wide seed that can be set only before
the first one exists (`ompl.util.RNG.setSeed`), so each query runs in a forked copy of this
process that sets the query's seed first: the same scene, query and seed give the same path
whatever was planned before (RRT-Connect stops at its first solution; the shortcutting runs a
fixed number of steps rather than for a time).
"""

from __future__ import annotations

import os
import pickle
from typing import Sequence

import numpy as np

from rndf.errors import RndfError
from rndf.robot.panda import Panda


class PlanningFailed(RndfError):
    """No collision-free path found (or the start or goal itself collides)."""


def _ompl():
    from ompl import base as ob, geometric as og, util as ou

    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    return ob, og, ou


def plan_joint_path(panda: Panda, start, goal, obstacles: Sequence[int] = (),
                    attached: Sequence[tuple[int, np.ndarray]] = (), mounted_on: int | None = None,
                    seed: int | None = None) -> np.ndarray:
    """(K, 7) joint waypoints from `start` to `goal`, each motion between them collision-free
    (`Panda.in_collision` with these obstacles, held bodies and mount); `PlanningFailed` otherwise.
    The arm is left where it was."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    saved = panda.joints()
    try:
        for name, q in (("start", start), ("goal", goal)):
            if not panda.within_limits(q):
                raise PlanningFailed(f"the {name} configuration is outside the Panda's joint limits")
            if panda.in_collision(q, obstacles, attached, mounted_on):
                raise PlanningFailed(f"the {name} configuration collides")
    finally:
        panda.set_joints(saved)
    if np.allclose(start, goal):
        return np.stack([start, goal])
    seed = int(panda.s.seed if seed is None else seed)
    return _in_fork(lambda: _plan(panda, start, goal, obstacles, attached, mounted_on, seed))


def _in_fork(fn):
    """fn() in a forked copy of this process (the scene with it); its result or its error."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:      # the child: never returns
        os.close(read)
        try:
            out = ("ok", fn())
        except Exception as exc:      # sent back and raised in the parent
            out = ("error", exc if isinstance(exc, RndfError) else RndfError(f"planner: {exc!r}"))
        with os.fdopen(write, "wb") as f:
            f.write(pickle.dumps(out))
        os._exit(0)
    os.close(write)
    with os.fdopen(read, "rb") as f:
        data = f.read()
    os.waitpid(pid, 0)
    if not data:
        raise PlanningFailed("the planning process died")
    kind, value = pickle.loads(data)
    if kind == "error":
        raise value
    return value


def _plan(panda: Panda, start, goal, obstacles, attached, mounted_on, seed: int) -> np.ndarray:
    ob, og, ou = _ompl()
    ou.RNG.setSeed(seed + 1)          # OMPL refuses seed 0; first thing in this process
    s = panda.s
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(panda.lower[i]))
        bounds.setHigh(i, float(panda.upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(
        lambda state: not panda.in_collision([state[i] for i in range(7)], obstacles, attached, mounted_on))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(float(s.resolution))
    a, b = space.allocState(), space.allocState()
    for i in range(7):
        a[i], b[i] = float(start[i]), float(goal[i])
    setup.setStartAndGoalStates(a, b)
    setup.setPlanner(og.RRTConnect(info))
    solved = setup.solve(float(s.plan_seconds))
    if not solved or not setup.haveExactSolutionPath():
        raise PlanningFailed(f"no collision-free path in {s.plan_seconds:g} s")
    path = setup.getSolutionPath()
    if s.shortcut_steps > 0:
        og.PathSimplifier(info).reduceVertices(path, int(s.shortcut_steps), int(s.shortcut_steps), 0.33)
    return np.array([[path.getState(k)[i] for i in range(7)] for k in range(path.getStateCount())])


def densify(waypoints: np.ndarray, max_step: float) -> np.ndarray:
    """The path with intermediate joint configurations so that no joint moves more than `max_step`
    (radians) between two of them (linear in joint space, as the planner checked it)."""
    out = [waypoints[0]]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(1, int(np.ceil(np.abs(b - a).max() / max_step)))
        out += [a + (b - a) * t for t in np.linspace(0, 1, n + 1)[1:]]
    return np.array(out)


def path_is_free(panda: Panda, waypoints: np.ndarray, obstacles: Sequence[int] = (),
                 attached: Sequence[tuple[int, np.ndarray]] = (), mounted_on: int | None = None,
                 max_step: float = 0.01) -> bool:
    """Whether every configuration along the path (densified to `max_step` radians) is collision-free."""
    saved = panda.joints()
    try:
        return not any(panda.in_collision(q, obstacles, attached, mounted_on) for q in densify(waypoints, max_step))
    finally:
        panda.set_joints(saved)

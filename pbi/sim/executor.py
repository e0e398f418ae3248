"""Executors for scenes: the relational world of a scene file, and the simulated robot.

Both follow the agent's executor protocol (:mod:`pbi.agent.executor`) with a scene as their
world: ``reset(scene)`` sets the world up and returns the observed state.

- :class:`SimExecutor` builds a :class:`~pbi.world.sim_robot.SimRobot` for the scene (the arm
  starts in perception's view posture), enrolls the scene's objects for stereo perception (in
  the :class:`~pbi.world.studio.PhotoStudio`) and hands the robot to a
  :class:`~pbi.agent.robot_executor.RobotExecutor`, which observes through the robot interface
  only. ``ground_truth=True`` abstracts the simulator's true object poses instead of
  perception (``debug_ground_truth_poses``): **for debugging only**; it says so in every
  report.
  A ``run_recorder`` (:class:`pbi.report.record.RunRecorder`) keeps what the run report
  needs: it is attached when the robot is built and told where each action begins and ends.
- :class:`SceneSymbolicExecutor` starts a :class:`~pbi.agent.executor.SymbolicExecutor` from
  the scene's nominal relational state (:func:`scene_state`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pbi.agent.executor import SymbolicExecutor
from pbi.agent.robot_executor import ObjectSource, RobotExecutor, StereoObjects
from pbi.belief.belief import Belief
from pbi.perception.enrollment import enroll
from pbi.perception.fusion import FusedEstimate
from pbi.perception.memory import ObjectMemory
from pbi.perception.perceiver import StereoPerception
from pbi.report.record import RunRecorder
from pbi.robot.description import TABLE, VIEW_POSTURE_Q
from pbi.robot.interface import Robot, StereoCalibration
from pbi.robot.objects import ObjectSpec
from pbi.symbols.belief_state import RelationalBelief
from pbi.symbols.literal import Atom
from pbi.symbols.state import State
from pbi.world.scene import Scene
from pbi.world.sim_robot import SimConfig, SimRobot
from pbi.world.studio import PhotoStudio
from pbi.world.video import VideoRecorder


def scene_state(scene: Scene) -> State:
    """The nominal relational state of a scene file: ``table(t)``, ``block(x)`` and
    ``upright(x)`` for every object, ``on`` from the piles, and the values ``size(x)`` (1
    small, 2 big) and ``colour(x)`` (1 red, 2 green)."""
    facts = {Atom("table", (TABLE,))}
    values: dict[Atom, int] = {}
    for o in scene.objects:
        facts.add(Atom("block", (o.id,)))
        facts.add(Atom("upright", (o.id,)))
        values[Atom("size", (o.id,))] = o.size_id
        values[Atom("colour", (o.id,))] = o.colour_id
    for pile in scene.piles:
        below = TABLE
        for oid in pile.objects:
            facts.add(Atom("on", (oid, below)))
            below = oid
    return State((TABLE, *scene.ids), frozenset(facts), values)


class SceneSymbolicExecutor(SymbolicExecutor):
    """A :class:`~pbi.agent.executor.SymbolicExecutor` whose world is a scene's nominal
    relational state."""

    def reset(self, scene: Scene) -> State:  # type: ignore[override]  # its world: a scene
        return super().reset(scene_state(scene))


class TruthObjects:
    """Object estimates from the simulator's true poses, certain and all shown in every
    view: **for debugging only**."""

    def __init__(self, robot: SimRobot, specs: tuple[ObjectSpec, ...]) -> None:
        self.sim = robot
        self.specs = specs

    def observe(self, robot: Robot) -> tuple[tuple[FusedEstimate, ...], StereoCalibration]:
        truth = self.sim.debug_ground_truth_poses()
        t = robot.time_s()
        out = tuple(FusedEstimate(o.id, truth[o.id][0], truth[o.id][1][:, 2], 1.0, 1, t,
                                  np.eye(3) * 1e-8, 1e-4, 1.0) for o in self.specs)
        return out, self.sim.calibration


class SimExecutor:
    """grab/puton on the simulated robot, states from perception (see the module docstring)."""

    def __init__(self, seed: int = 0, ground_truth: bool = False, video: bool = False,
                 frames: int = 2, move_s: float = 2.0, config: SimConfig | None = None,
                 run_recorder: RunRecorder | None = None,
                 make_robot: Callable[..., SimRobot] = SimRobot) -> None:
        self.make_robot = make_robot  # (scene, config, seed) -> the simulated robot
        self.seed = seed
        self.ground_truth = ground_truth
        self.video = video
        self.frames = frames
        self.move_s = move_s
        self.config = config
        self.run_recorder = run_recorder
        self.robot: SimRobot | None = None
        self.executor: RobotExecutor | None = None
        self.recorder: VideoRecorder | None = None
        self._enroll_cache: dict = {}

    @property
    def name(self) -> str:
        return "sim-ground-truth (debugging only)" if self.ground_truth else "sim"

    @property
    def report(self) -> dict:
        return self.executor.report if self.executor is not None else {}

    @property
    def belief(self) -> Belief:
        if self.executor is None:
            raise RuntimeError("no belief before reset()")
        return self.executor.belief

    # what the agent's looking policy reads of the robot executor (pbi.agent.looking)
    @property
    def relational(self) -> RelationalBelief | None:
        return self.executor.relational if self.executor is not None else None

    @property
    def views(self) -> dict:
        return self.executor.views if self.executor is not None else {}

    @property
    def view_calibrations(self) -> dict:
        return self.executor.view_calibrations if self.executor is not None else {}

    @property
    def looked(self) -> set[str]:
        return self.executor.looked if self.executor is not None else set()

    @property
    def gone(self) -> set[str]:
        """Objects a slip dropped that no view has shown since."""
        return self.executor.gone if self.executor is not None else set()

    @property
    def memory(self) -> ObjectMemory:
        if self.executor is None:
            raise RuntimeError("no memory before reset()")
        return self.executor.memory

    def reset(self, scene: Scene) -> State:
        self.close()
        base = self.config or SimConfig()
        cfg = SimConfig(**{**base.__dict__, "initial_q": tuple(VIEW_POSTURE_Q)})
        self.robot = self.make_robot(scene, cfg, seed=self.seed)
        source: ObjectSource
        if self.ground_truth:
            source = TruthObjects(self.robot, scene.objects)
        else:
            db = enroll(scene.objects, PhotoStudio(), cache=self._enroll_cache)
            source = StereoObjects(scene.objects, StereoPerception(db), self.frames)
        self.executor = RobotExecutor(self.robot, scene.objects, source, self.move_s,
                                      self.name, rig=self.robot.world.rig, ptu=self.robot.ptu)
        if self.video:
            self.recorder = VideoRecorder()
            self.robot.step_callbacks.append(self.recorder)
        if self.run_recorder is not None:
            self.run_recorder.attach(scene.objects, self.robot, self.executor)
        return self.executor.observe()

    def act(self, action: Atom) -> State:
        if self.executor is None:
            raise RuntimeError("act() before reset()")
        if self.run_recorder is None:
            return self.executor.act(action)
        self.run_recorder.begin_act(action)
        state = self.executor.act(action)
        self.run_recorder.end_act()
        return state

    def look(self, view: str) -> State:
        if self.executor is None:
            raise RuntimeError("look() before reset()")
        return self.executor.look(view)

    def save_video(self, path: str | os.PathLike) -> Path | None:
        if self.recorder is None or not self.recorder.frames:
            return None
        return self.recorder.save(path)

    def close(self) -> None:
        if self.robot is not None:
            self.robot.close()
            self.robot = None
            self.executor = None


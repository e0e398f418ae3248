"""What a simulated run records for its report, beside ``steps.jsonl``: per-step artifacts.

:class:`RunRecorder` is handed to :class:`~pbi.sim.executor.SimExecutor`, which calls
:meth:`~RunRecorder.attach` when it has built the robot (before the first observation),
:meth:`~RunRecorder.begin_act` and :meth:`~RunRecorder.end_act` around every action, and
:meth:`~RunRecorder.save` at the end. Recording only copies what the run computes anyway;
every figure is drawn afterwards (:mod:`pbi.report.figures`). The run folder gets::

    objects.json                the scene's objects (ObjectSpec fields)
    replay/geometry.json        the 3-D replay (pbi.report.replay)
    replay/trajectory.npz
    steps/reset/perception.npz  the stereo frame behind the first state, and what was matched
    steps/K/step.json           action K: simulated start and end time, the belief before it
                                (joints, held object, believed object poses: Fig. 3)
    steps/K/tactile.npz         the tactile trace of closing (grab) or releasing (puton): Fig. 5
    steps/K/perception.npz      the stereo frame observed after action K: Fig. 2

``perception.npz`` holds ``left`` and ``right`` (H, W, 3) uint8, all keypoints of either image
(``left_kp``, ``right_kp``: (N, 2) pixel u, v) and, for each identified object ``i`` (in
``ids``, with ``confidence``), its inlier pairs ``left_uv_i``, ``right_uv_i`` (M, 2): the last
of the frames fused in that observation. The plans' sweep costs and start and end postures
(Fig. 3 and 4) are in the motor result's ``details.plan`` in ``steps.jsonl``. All files are
written atomically (:mod:`pbi.files`).
"""

from __future__ import annotations

import dataclasses
import io
import json
import logging
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.agent.robot_executor import RobotExecutor
from pbi.belief.configuration import Configuration
from pbi.files import write_bytes_atomic, write_json_atomic
from pbi.perception.perceiver import Percept, StereoPerception
from pbi.report.replay import SimulatedRobot, TrajectoryRecorder
from pbi.robot.interface import StereoFrame
from pbi.robot.objects import ObjectSpec
from pbi.symbols.literal import Atom

log = logging.getLogger(__name__)

OBJECTS_FILE = "objects.json"
REPLAY_DIR = "replay"
STEPS_DIR = "steps"
RESET = "reset"


def step_dir(run_dir: str | os.PathLike, label: int | str) -> Path:
    """The folder of step ``label`` (an action index, or ``"reset"``) in a run folder."""
    return Path(run_dir) / STEPS_DIR / str(label)


def _npz_bytes(**arrays: ArrayLike) -> bytes:
    buf = io.BytesIO()
    # numpy's stubs let **arrays fill the allow_pickle flag (numpy >= 2.1), a bool
    np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    return buf.getvalue()


def _quat(mat: np.ndarray) -> list[float]:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, float).ravel())
    return q.round(6).tolist()


def belief_snapshot(configuration: Configuration) -> dict:
    """The internal model at a configuration: its joints, the held object and the objects'
    poses (the held one where the hand holds it), as JSON."""
    return {"q": np.round(configuration.q, 6).tolist(),
            "held": configuration.belief.held_object,
            "objects": {o.id: {"pos": configuration.object_pose(o.id)[0].round(6).tolist(),
                               "quat": _quat(configuration.object_pose(o.id)[1])}
                        for o in configuration.objects}}


class _RecordingPerception:
    """A stereo perception that keeps its last frame and percept for the recorder."""

    def __init__(self, inner: StereoPerception, recorder: RunRecorder) -> None:
        self._inner = inner
        self._recorder = recorder

    def perceive(self, frame: StereoFrame) -> Percept:
        percept = self._inner.perceive(frame)
        self._recorder.pending_perception = (frame, percept)  # written once per observation
        return percept

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


class RunRecorder:
    """Per-step artifacts of a simulated run (module docstring) in ``out``."""

    def __init__(self, out: str | os.PathLike, fps: float = 25.0) -> None:
        self.out = Path(out)
        self.fps = fps
        self.trajectory: TrajectoryRecorder | None = None
        self.pending_perception: tuple[StereoFrame, Percept] | None = None
        self._executor: RobotExecutor | None = None
        self._robot: SimulatedRobot | None = None
        self._label: int | str = RESET
        self._step: dict = {}
        self._acts = 0
        #: wall seconds spent recording (the trajectory's step callback included)
        self.seconds = 0.0

    def attach(self, objects: Sequence[ObjectSpec], robot: SimulatedRobot,
               executor: RobotExecutor) -> None:
        """Start recording a run of ``robot`` (a SimRobot) driven by ``executor`` (a
        RobotExecutor) on a scene with ``objects`` (ObjectSpec)."""
        self._robot, self._executor = robot, executor
        for sub in (STEPS_DIR, REPLAY_DIR):  # an earlier run's artifacts in the same folder
            shutil.rmtree(self.out / sub, ignore_errors=True)
        write_json_atomic(self.out / OBJECTS_FILE, [dataclasses.asdict(o) for o in objects])
        self.trajectory = TrajectoryRecorder(robot, {o.id: o.colour for o in objects}, self.fps)
        robot.step_callbacks.append(self._timed(self.trajectory))
        source = executor.source
        if hasattr(source, "perception"):  # stereo perception (not the debugging truth)
            source.perception = _RecordingPerception(source.perception, self)

    def _timed(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                self.seconds += time.perf_counter() - t0
        return call

    def begin_act(self, action: Atom) -> None:
        """Before action number k (counted from 0) starts."""
        t0 = time.perf_counter()
        robot, executor = self._attached("begin_act")
        self._flush_perception()
        self._label = self._acts
        self._acts += 1
        self._step = {"step": self._label, "action": str(action),
                      "t_begin_s": robot.time_s(),
                      "belief_before": belief_snapshot(executor.measured())}
        self.seconds += time.perf_counter() - t0

    def end_act(self) -> None:
        """After the action and the observation that follows it."""
        t0 = time.perf_counter()
        robot, executor = self._attached("end_act")
        step = dict(self._step, t_end_s=robot.time_s())
        folder = step_dir(self.out, self._label)
        write_json_atomic(folder / "step.json", step, indent=None)
        motor = getattr(executor, "last_result", None)
        trace = getattr(motor, "tactile", None)
        if trace is not None and motor is not None and len(trace.time_s):  # a trace has a motor
            kind = "closing" if motor.action.startswith("grab") else "releasing"
            write_bytes_atomic(folder / "tactile.npz", _npz_bytes(
                time_s=np.asarray(trace.time_s, float), scalars=np.asarray(trace.scalars, float),
                kind=np.array(kind)))
        self._flush_perception()
        self.seconds += time.perf_counter() - t0

    def _attached(self, method: str) -> tuple[SimulatedRobot, RobotExecutor]:
        if self._robot is None or self._executor is None:
            raise RuntimeError(f"{method}() before attach()")
        return self._robot, self._executor

    def _flush_perception(self) -> None:
        if self.pending_perception is None:
            return
        frame, p = self.pending_perception
        self.pending_perception = None
        arrays = {"left": frame.left, "right": frame.right, "time_s": np.array(frame.time_s),
                  "left_kp": np.asarray(p.left_keypoints.uv, np.float32).reshape(-1, 2),
                  "right_kp": np.asarray(p.right_keypoints.uv, np.float32).reshape(-1, 2),
                  "ids": np.array([e.id for e in p.estimates], dtype="U16"),
                  "confidence": np.array([e.confidence for e in p.estimates], float),
                  "not_seen": np.array(p.not_seen, dtype="U16")}
        for i, e in enumerate(p.estimates):
            arrays[f"left_uv_{i}"] = np.asarray(e.left_uv, np.float32).reshape(-1, 2)
            arrays[f"right_uv_{i}"] = np.asarray(e.right_uv, np.float32).reshape(-1, 2)
        write_bytes_atomic(step_dir(self.out, self._label) / "perception.npz",
                           _npz_bytes(**arrays))

    def save(self) -> None:
        """Write what is still pending and the replay (at the end of the run)."""
        t0 = time.perf_counter()
        self._flush_perception()
        if self.trajectory is not None:
            self.trajectory.save(self.out / REPLAY_DIR)
        self.seconds += time.perf_counter() - t0


# ------------------------------------------------------------------ reading back
@dataclass(frozen=True)
class RecordedKeypoints:
    uv: np.ndarray


@dataclass(frozen=True)
class RecordedEstimate:
    id: str
    confidence: float
    left_uv: np.ndarray
    right_uv: np.ndarray


@dataclass(frozen=True)
class RecordedPercept:
    """What :func:`pbi.perception.overlay.overlay_image` reads of a percept, read back from
    ``perception.npz``; ``left``, ``right`` the stereo images."""

    left: np.ndarray
    right: np.ndarray
    left_keypoints: RecordedKeypoints
    right_keypoints: RecordedKeypoints
    estimates: tuple[RecordedEstimate, ...]
    not_seen: tuple[str, ...]


def read_perception(path: str | os.PathLike) -> RecordedPercept:
    with np.load(path) as z:
        ests = tuple(RecordedEstimate(str(i), float(c), z[f"left_uv_{k}"], z[f"right_uv_{k}"])
                     for k, (i, c) in enumerate(zip(z["ids"], z["confidence"], strict=True)))
        return RecordedPercept(z["left"], z["right"], RecordedKeypoints(z["left_kp"]),
                               RecordedKeypoints(z["right_kp"]), ests,
                               tuple(str(s) for s in z["not_seen"]))


def read_tactile(path: str | os.PathLike) -> tuple[str, np.ndarray, np.ndarray]:
    """(kind, time_s (N,), scalars (N, 6)) of a ``tactile.npz``."""
    with np.load(path) as z:
        return str(z["kind"]), z["time_s"], z["scalars"]


def read_step(run_dir: str | os.PathLike, label: int | str) -> dict | None:
    p = step_dir(run_dir, label) / "step.json"
    return json.loads(p.read_text()) if p.exists() else None

"""Videos of what the robot did: frames from a model camera, written as MP4 (H.264)."""

from __future__ import annotations

import os
from pathlib import Path

import imageio.v2 as imageio
import numpy as np

from pbi.world.sim_robot import SimRobot


class VideoRecorder:
    """Collects frames from a :class:`~pbi.world.sim_robot.SimRobot` at ``fps`` of simulated time.

    Attach with ``robot.step_callbacks.append(recorder)``; call :meth:`save` at the end. The file
    is written to a temporary name and renamed, so an interrupted run leaves no broken video.
    """

    def __init__(self, camera: str = "overview", fps: int = 25) -> None:
        self.camera = camera
        self.fps = fps
        self.frames: list[np.ndarray] = []
        self._next_t = 0.0

    def __call__(self, robot: SimRobot) -> None:
        t = robot.time_s()
        if t + 1e-9 >= self._next_t:
            self.frames.append(robot.render(self.camera))
            self._next_t = t + 1.0 / self.fps

    def save(self, path: str | os.PathLike) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
        # the writer bound before the with: imageio's stubs type __enter__'s result as the base
        # class (without append_data), though it returns the writer itself
        w = imageio.get_writer(tmp, fps=self.fps, codec="libx264", quality=7,
                               macro_block_size=16, ffmpeg_log_level="error")
        with w:
            for f in self.frames:
                w.append_data(f)
        os.replace(tmp, path)
        return path

"""Shared test set-up: headless rendering, and the checkout's root for tests that run commands."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

REPO = Path(__file__).resolve().parents[1]

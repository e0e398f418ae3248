"""pbi — planning by inference.

An integrated manipulation stack in which one principle, approximate inference in graphical
models, works on every level: the multi-task motor controller, AICO trajectory optimisation,
tactile grasping, and relational planning with learned noisy indeterministic deictic rules.
See ``docs/architecture.md`` for the map of packages onto layers.
"""

import os

__version__ = "0.1.0"

# MuJoCo picks its OpenGL backend when it is first imported: pbi renders offscreen, headless
# (EGL on Mesa), unless the caller chose a backend already.
os.environ.setdefault("MUJOCO_GL", "egl")

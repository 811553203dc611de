"""MuJoCo digital twin of the bilateral UR5e setup."""

import os

# Offscreen rendering without a display: EGL (Mesa on the CPU here). Must be set before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

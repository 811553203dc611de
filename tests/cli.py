"""Run the real, installed LeRobot CLIs in a subprocess, offline and headless."""

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent


def run_cli(name: str, *args: str, timeout_s: float = 600.0, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run `BIN/name args...`; returns the completed process with stdout and stderr merged into `.stdout`."""
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    return subprocess.run(
        [str(BIN / name), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout_s,
        env=env,
        cwd=cwd,
    )

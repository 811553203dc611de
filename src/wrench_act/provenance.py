"""Where a measurement came from: the code's commit, the packages' versions, the machine and the command line."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from importlib import metadata, resources
from pathlib import Path

# The code that runs: the checkout this package is imported from (a source tree, a git worktree), whatever the
# working directory.
PACKAGE_DIR = Path(str(resources.files("wrench_act"))).resolve()


def git_commit(directory: Path | None = None) -> str:
    """The checked-out commit of the git checkout holding `directory` (default: the one this package is imported
    from), with `-dirty` when tracked files differ from it; "unknown" outside a checkout (an installed wheel)."""
    cwd = str(directory or PACKAGE_DIR)
    try:
        if directory is None:  # an installed copy inside some checkout (a venv in a repository) is not its code
            subprocess.run(
                ["git", "ls-files", "--error-unmatch", "__init__.py"],
                cwd=cwd,
                capture_output=True,
                timeout=10,
                check=True,
            )
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "not installed"


def _cpu_model() -> str:
    """The CPU's model name as the kernel reports it (Linux), else what the platform module knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _torch_cpu_capability() -> str:
    """The vector instruction set torch's CPU kernels dispatch to (AVX2, AVX512, ...): kernels of another set may
    sum in another order, so that two machines train different weights from the same data and seed."""
    try:
        import torch
    except ImportError:
        return "torch not installed"
    return str(torch.backends.cpu.get_cpu_capability())


def provenance(directory: Path | None = None) -> dict[str, object]:
    """Commit, versions of wrench_act, LeRobot, torch and MuJoCo, the machine and the command line."""
    return {
        "commit": git_commit(directory),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
        "versions": {
            name: _version(dist)
            for name, dist in (
                ("wrench_act", "lerobot_robot_wrench_act"),
                ("lerobot", "lerobot"),
                ("torch", "torch"),
                ("mujoco", "mujoco"),
            )
        },
        "machine": {
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpu_model": _cpu_model(),
            "torch_cpu_capability": _torch_cpu_capability(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
        },
    }


def write_result(path: Path, result: dict, record: dict[str, object] | None = None) -> None:
    """Write a measurement's `result` as JSON with its provenance (commit, command, versions, machine): this
    process's, with the entries of `record` (what a long run took when it started) in their place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result | provenance() | (record or {}), indent=1) + "\n")

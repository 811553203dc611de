"""Installed from its wheel, everything works: the package carries what its commands need at run time.

The sdist is built from the tracked files, the wheel from the unpacked sdist (as pip builds it for a user), and
the wheel is installed without dependencies into a temporary target, first on PYTHONPATH over this checkout's
editable install. The smallest main job then runs from there, and every Python process it starts reports which
copy of `wrench_act` it imported.
"""

import os
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from tests.cli import BIN

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]
SMALL_DEMO = [
    "--episodes=2",
    "--train-steps=2",
    "--pretrain-steps=2",
    "--eval-episodes=1",
    "--camera-height=32",
    "--camera-width=48",
    "--batch-size=2",
]
# Put first on PYTHONPATH, this makes every Python process write the `wrench_act` it imported when it exits.
IMPORT_REPORTER = """
import atexit, os, sys

def _report():
    module = sys.modules.get("wrench_act")
    if module is not None:
        with open(os.environ["WRENCH_ACT_IMPORT_LOG"], "a") as log:
            log.write(f"{os.path.basename(sys.argv[0])}\\t{module.__file__}\\n")

atexit.register(_report)
"""


def _build(backend_call: str, source: Path, out: Path) -> Path:
    """Run setuptools' PEP 517 backend in `source` (no network: the venv's setuptools); the file it made."""
    out.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        [sys.executable, "-c", f"from setuptools import build_meta; print(build_meta.{backend_call}({str(out)!r}))"],
        cwd=source, capture_output=True, text=True, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return out / proc.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The sdist, the wheel built from it, and the target folder the wheel is installed into."""
    work = tmp_path_factory.mktemp("wheel")
    checkout = work / "checkout"
    tracked = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split("\0")
    for name in filter(None, tracked):
        src, dst = ROOT / name, checkout / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            dst.symlink_to(os.readlink(src))
        elif src.exists():
            shutil.copy2(src, dst)
    sdist = _build("build_sdist", checkout, work / "dist")
    with tarfile.open(sdist) as archive:
        archive.extractall(work / "unpacked", filter="data")
    (unpacked,) = (work / "unpacked").iterdir()
    wheel = _build("build_wheel", unpacked, work / "dist")
    target = work / "target"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--target", str(target), str(wheel)],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert pip.returncode == 0, pip.stdout[-2000:] + pip.stderr[-2000:]
    return {"sdist": sdist, "wheel": wheel, "target": target, "work": work}


def test_wheel_carries_the_configs_and_scene_assets(installed: dict[str, Path]) -> None:
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for config in sorted((ROOT / "configs").glob("*.json")):
        assert f"wrench_act/configs/{config.name}" in names, f"{config.name} is not in the wheel"
    for asset in sorted((ROOT / "src" / "wrench_act" / "sim" / "assets").glob("*.xml")):
        assert f"wrench_act/sim/assets/{asset.name}" in names, f"{asset.name} is not in the wheel"


def test_main_job_runs_from_the_installed_wheel_in_every_process(installed: dict[str, Path]) -> None:
    target, work = installed["target"], installed["work"]
    reporter = work / "reporter"
    reporter.mkdir()
    (reporter / "sitecustomize.py").write_text(IMPORT_REPORTER)
    log = work / "imports.tsv"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(target), str(reporter)]),
        "WRENCH_ACT_IMPORT_LOG": str(log),
        "MUJOCO_GL": "egl",
        "HF_HUB_OFFLINE": "1",
        "HF_DATASETS_OFFLINE": "1",
    }
    out = work / "demo"
    # Run from outside the checkout, with the console script pip installed beside the package.
    proc = subprocess.run(
        [str(BIN / "python"), str(target / "bin" / "wrench-act-demo"), f"--output-dir={out}", *SMALL_DEMO],
        cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=900, check=False,
    )
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "success rate: " in proc.stdout, proc.stdout[-2000:]

    imports = [line.split("\t") for line in log.read_text().splitlines()]
    programs = {program for program, _ in imports}
    assert {"wrench-act-demo", "pretrain_backbone.py", "lerobot-train", "lerobot-eval"} <= programs, imports
    for program, module_file in imports:
        assert Path(module_file).resolve().is_relative_to(target.resolve()), (
            f"{program} imported wrench_act from {module_file}, not from the installed wheel"
        )

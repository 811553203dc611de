"""Files that ship inside the package (scene assets, LeRobot configs), found through the package itself with
`importlib.resources`, never through a checkout's layout: a wheel installed into any environment has them."""

from importlib import resources
from pathlib import Path


def package_path(*parts: str) -> Path:
    """A file or folder inside the installed `wrench_act` package (a real path: MuJoCo and LeRobot open files)."""
    return Path(str(resources.files("wrench_act").joinpath(*parts)))


ASSETS_DIR = package_path("sim", "assets")
CONFIGS_DIR = package_path("configs")


def packaged_config(name: str) -> Path:
    """The packaged LeRobot config `name` (e.g. `train_wrench_act_cpu_smoke.json`), the file a checkout's
    top-level `configs/` links to."""
    path = CONFIGS_DIR / name
    if not path.is_file():
        available = sorted(p.name for p in CONFIGS_DIR.glob("*.json"))
        raise FileNotFoundError(f"no packaged config {name!r}; available: {available}")
    return path

"""The package's layers point one way: each module imports only from lower layers (or its own part), and importing
a module registers nothing and loads no heavy library it does not use."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "wrench_act"

# Each top-level part of `wrench_act` and its layer, lowest first. A part may import its own modules and any part
# of a strictly lower layer, at module level or inside a function alike.
LAYER = {
    # foundations: names, units, frames, statistics
    "errors": 0,
    "choices": 0,
    "features": 0,
    "spatial": 0,
    "stats": 0,
    "provenance": 0,
    "package_files": 0,
    "ffmpeg_log": 0,
    "inference_rate": 0,
    "interrupt": 0,
    # the arm interface, the safety layer, the force-mode and impedance laws
    "safety": 1,
    "arm": 1,
    "study": 1,  # the study's statistics, verdicts and report, on the foundations only
    "control": 2,
    "observation": 2,
    "conversion": 3,
    # backends: the twin, the real drivers, the fake UR controller built on the twin
    "sim": 4,
    "drivers": 4,
    "fake_ur": 5,
    "dataset_card": 5,  # the hub card of a twin dataset, from its records and the task and operator it names
    # one follower settings object, one factory per role
    "follower_settings": 6,
    "backends": 7,
    # LeRobot's types
    "cameras": 8,
    "robots": 8,
    "teleop": 8,
    "envs": 8,
    "policies": 8,
    # the robot rollout and the plugin's registration
    "rollout": 9,
    "plugin": 9,
    # commands
    "scripts": 10,
}


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "<package>"


def _imports() -> list[tuple[str, str]]:
    """(importing module, imported wrench_act module) for every import statement in the package."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            else:
                continue
            found += [(module, name) for name in names if name.startswith("wrench_act.")]
    return found


def test_every_part_of_the_package_has_a_layer() -> None:
    parts = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir() if p.suffix == ".py" or p.is_dir()}
    parts -= {"__init__", "__pycache__", "configs"}
    assert parts == set(LAYER)


def test_no_module_imports_from_a_layer_above_or_beside_it() -> None:
    upward = [
        f"{importer} imports {imported}"
        for importer, imported in _imports()
        if _part(importer) != _part(imported) and LAYER[_part(imported)] >= LAYER.get(_part(importer), -1)
    ]
    assert not upward


@pytest.mark.parametrize(
    ("modules", "heavy"),
    [
        (["wrench_act"], {"torch", "mujoco", "lerobot"}),
        # A real arm's driver process: no LeRobot, torch or MuJoCo (it starts in well under a second).
        (
            ["wrench_act.drivers.ur.follower", "wrench_act.drivers.ur.leader", "wrench_act.drivers.driver_process"],
            {"torch", "mujoco", "lerobot"},
        ),
        # A robot config is data: no twin (lerobot.robots itself loads torch).
        (["wrench_act.robots.ur5e_follower.config_ur5e_follower"], {"mujoco"}),
    ],
)
def test_importing_loads_no_library_the_module_does_not_need(modules: list[str], heavy: set[str]) -> None:
    code = f"import sys\nfor m in {modules!r}: __import__(m)\nprint(sorted({{m.split('.')[0] for m in sys.modules}}))"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert not heavy & set(ast.literal_eval(loaded.stdout.strip()))


def test_importing_the_package_registers_no_lerobot_type_until_the_plugin_is_imported() -> None:
    code = (
        "import wrench_act\n"
        "from lerobot.robots.config import RobotConfig\n"
        "before = 'ur5e_follower' in RobotConfig.get_known_choices()\n"
        "import wrench_act.plugin\n"
        "print(before, 'ur5e_follower' in RobotConfig.get_known_choices())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "True"]

"""What commands need at run time is found through the package (`wrench_act.package_files`), so a wheel installed
anywhere has it; a checkout's top-level `configs/` is the packaged folder itself, not a second copy."""

import ast
from pathlib import Path

import pytest

from wrench_act.package_files import CONFIGS_DIR, package_path, packaged_config

ROOT = Path(__file__).resolve().parents[1]


def test_no_module_finds_files_through_its_own_location() -> None:
    """`Path(__file__).parents[k]` is how a module reaches into a checkout's layout; none may use `__file__`."""
    offenders = []
    for module in sorted(package_path().rglob("*.py")):
        tree = ast.parse(module.read_text(), filename=str(module))
        offenders += [
            f"{module.relative_to(package_path())}:{node.lineno}"
            for node in ast.walk(tree)
            if isinstance(node, ast.Name) and node.id == "__file__"
        ]
    assert not offenders, f"modules locating files through __file__: {offenders}"


def test_checkout_configs_folder_is_the_packaged_one() -> None:
    assert (ROOT / "configs").resolve() == CONFIGS_DIR.resolve()
    assert packaged_config("record_fake_pair.json").is_file()


def test_unknown_packaged_config_names_the_available_ones() -> None:
    with pytest.raises(FileNotFoundError, match="train_wrench_act_cpu_smoke.json"):
        packaged_config("nonexistent.json")


@pytest.mark.parametrize(
    "name, teleop_type",
    [
        ("record_fake_pair.json", "UR5eBilateralLeaderConfig"),
        ("record_real_pair.json", "UR5eBilateralLeaderConfig"),
        ("record_fake_vr.json", "UR5eVRPoseConfig"),
        ("record_real_vr.json", "UR5eVRPoseConfig"),
    ],
)
def test_shipped_record_configs_parse_as_lerobot_record_configs(name: str, teleop_type: str) -> None:
    """`lerobot-record --config_path=<shipped file>` gets past its parser: every field exists with a valid value."""
    import draccus
    from lerobot.scripts.lerobot_record import RecordConfig

    import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)

    config = draccus.parse(config_class=RecordConfig, config_path=str(packaged_config(name)), args=[])
    assert type(config.robot).__name__ == "UR5eFollowerConfig" and config.robot.backend == "ur_rtde"
    assert type(config.teleop).__name__ == teleop_type
    if teleop_type == "UR5eVRPoseConfig":
        assert config.robot.action_space == "pose" and config.teleop.follower_ip == config.robot.robot_ip

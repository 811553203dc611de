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


@pytest.mark.parametrize(
    "calibrate, records",
    [
        ("calibrate_fake_follower.json", ("record_fake_pair.json", "record_fake_vr.json")),
        ("calibrate_real_follower.json", ("record_real_pair.json", "record_real_vr.json")),
    ],
)
def test_shipped_payload_check_configs_check_the_payload_their_recordings_require(
    calibrate: str, records: tuple[str, ...]
) -> None:
    """`lerobot-calibrate --config_path=<shipped file>` parses, and checks the arm, payload and id that the
    recordings on the same arm use: a check it saves is the one their `lerobot-record` looks for."""
    import draccus
    from lerobot.scripts.lerobot_calibrate import CalibrateConfig
    from lerobot.scripts.lerobot_record import RecordConfig

    import wrench_act.plugin  # noqa: F401  (registers the LeRobot types)
    from wrench_act.robots.ur5e_follower import UR5eFollower

    check = draccus.parse(config_class=CalibrateConfig, config_path=str(packaged_config(calibrate)), args=[]).robot
    assert check.backend == "ur_rtde" and check.bring_up_without_cameras
    for name in records:
        robot = draccus.parse(config_class=RecordConfig, config_path=str(packaged_config(name)), args=[]).robot
        assert (robot.robot_ip, robot.id, robot.calibration_dir) == (check.robot_ip, check.id, check.calibration_dir)
        assert (robot.ur_rtde.payload_mass_kg, tuple(robot.ur_rtde.payload_cog_m)) == (
            check.ur_rtde.payload_mass_kg,
            tuple(check.ur_rtde.payload_cog_m),
        ), name
        assert UR5eFollower(robot).calibration_fpath == UR5eFollower(check).calibration_fpath

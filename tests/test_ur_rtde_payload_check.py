"""The follower's payload check: a wrong payload hides in the sensor's zero at one orientation and shows only as the
tool turns, so the check tilts the tool at rest and fits what the payload leaves unmodelled. Against the fake, whose
tool (gripper and peg) weighs 1.05 kg, driven by the real ur_rtde wheel and the stock `lerobot-calibrate`."""

import json
from dataclasses import replace

import numpy as np
import pytest

from tests.cli import run_cli
from tests.fake_ur import PEG_PAYLOAD, TEST_DRIVER, dashboard, fake_ur
from wrench_act.cameras import fake_ur_cameras
from wrench_act.control.handle_gravity import calibration_orientations
from wrench_act.control.payload_check import fit_payload_error, payload_check_problems
from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
from wrench_act.errors import PayloadMismatchError
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.spatial import cross3, rotation_error, rotvec_to_matrix

HOST = "127.0.0.25"
DRIVER = UrRtdeSettings(max_cycle_gap_s=0.2, max_stream_age_s=0.5, controller_watchdog_hz=5.0, **TEST_DRIVER)
GRAVITY = np.array([0.0, 0.0, -9.80665])


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory):
    with fake_ur(HOST, tmp_path_factory.mktemp("fake_ur") / "fake_ur.log") as proc:
        yield proc


def _fresh_scene() -> None:
    assert dashboard(HOST, "fake clear_stops").startswith("fake:")
    assert dashboard(HOST, "fake reset 0").startswith("fake: scene reset")


def _model_check(true_kg: float, true_cog: np.ndarray, set_kg: float, set_cog: np.ndarray):
    """The payload check on readings made from the model, zeroed at the start orientation, and its problems."""
    rotations = calibration_orientations(rotvec_to_matrix(np.array([np.pi, 0.0, 0.0])), 0.5)

    def compensated(r: np.ndarray) -> np.ndarray:
        g = r.T @ GRAVITY
        return np.concatenate([(true_kg - set_kg) * g, cross3(true_kg * true_cog - set_kg * set_cog, g)])

    zero = compensated(rotations[0])
    readings = np.stack([compensated(r) - zero for r in rotations])
    check = fit_payload_error(readings, np.stack(rotations), GRAVITY, set_kg, tuple(set_cog))
    return check, payload_check_problems(check, 0.15, 0.15, 1.0, 0.1, 9.80665)


def test_the_fit_recovers_a_payload_s_mass_and_centre_of_gravity_errors_from_five_orientations() -> None:
    """A tool 0.3 kg heavier than entered, its centre 2 cm further out: the check gives back both, and the limits
    name the mass and the centre of gravity."""
    true_cog = np.array([0.0, 0.0, 0.085])
    check, problems = _model_check(1.35, true_cog, 1.05, np.array([0.0, 0.0, 0.065]))
    assert check.measured_mass_kg == pytest.approx(1.35, abs=1e-9)
    assert np.allclose(check.measured_cog_m, true_cog, atol=1e-9)
    assert len(problems) == 2
    assert "payload_mass_kg is 1.050 kg but the tool weighs 1.350 kg" in problems[0]
    assert "payload_cog_m" in problems[1]


def test_a_right_mass_with_a_wrong_centre_of_gravity_is_refused() -> None:
    """The mass error is exactly zero, so only the first moment tells: the centre 3 cm off is 0.31 Nm of weight."""
    check, problems = _model_check(1.05, np.array([0.0, 0.0, 0.095]), 1.05, np.array([0.0, 0.0, 0.065]))
    assert check.mass_error_kg == pytest.approx(0.0, abs=1e-9)
    assert len(problems) == 1 and "payload_cog_m" in problems[0]


def test_the_stock_lerobot_calibrate_checks_the_follower_s_payload_and_saves_it(fake, tmp_path) -> None:
    """With the true payload entered, the check measures the fake's 1.05 kg tool within 0.05 kg, saves the check
    where LeRobot keeps robot calibrations, and a follower built with the same payload then counts as calibrated;
    one with another payload does not."""
    _fresh_scene()
    proc = run_cli(
        "lerobot-calibrate",
        "--robot.type=ur5e_follower",
        "--robot.backend=ur_rtde",
        f"--robot.robot_ip={HOST}",
        "--robot.bring_up_without_cameras=true",
        f"--robot.calibration_dir={tmp_path}",
        "--robot.id=bench",
        f"--robot.ur_rtde.payload_mass_kg={PEG_PAYLOAD['payload_mass_kg']}",
        "--robot.ur_rtde.payload_cog_m=[" + ",".join(map(str, PEG_PAYLOAD["payload_cog_m"])) + "]",
        "--robot.ur_rtde.busy_wait_pacing=false",
        f"--robot.ur_rtde.max_cycle_gap_s={DRIVER.max_cycle_gap_s}",
        f"--robot.ur_rtde.controller_watchdog_hz={DRIVER.controller_watchdog_hz}",
        timeout_s=180,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    saved = json.loads((tmp_path / "bench.json").read_text())
    assert abs(saved["mass_error_kg"]) < 0.05, saved
    assert saved["poses"] == 5
    robot = UR5eFollower(
        UR5eFollowerConfig(
            backend="ur_rtde",
            robot_ip=HOST,
            ur_rtde=DRIVER,
            id="bench",
            calibration_dir=tmp_path,
            cameras=fake_ur_cameras(HOST, 32, 32),
            camera_height=32,
            camera_width=32,
        )
    )
    robot.connect()
    try:
        assert robot.is_calibrated
    finally:
        robot.disconnect()
    regripped = UR5eFollowerConfig(
        backend="ur_rtde",
        robot_ip=HOST,
        ur_rtde=replace(DRIVER, payload_mass_kg=1.2),
        id="bench",
        calibration_dir=tmp_path,
        bring_up_without_cameras=True,
    )
    assert not UR5eFollower(regripped).is_calibrated  # the check was of another payload


def test_a_payload_entered_0_3_kg_heavy_is_refused_naming_the_field_and_the_tool_s_weight(fake, tmp_path) -> None:
    """The check finds the 1.05 kg tool under a 1.35 kg entry, refuses with the field to correct, saves nothing,
    leaves force mode off and the tool back where it started."""
    _fresh_scene()
    heavy = replace(DRIVER, payload_mass_kg=PEG_PAYLOAD["payload_mass_kg"] + 0.3)
    robot = UR5eFollower(
        UR5eFollowerConfig(
            backend="ur_rtde",
            robot_ip=HOST,
            ur_rtde=heavy,
            id="heavy",
            calibration_dir=tmp_path,
            bring_up_without_cameras=True,
        )
    )
    robot.connect(calibrate=False)
    start = robot.get_observation()
    try:
        with pytest.raises(PayloadMismatchError, match=r"payload_mass_kg is 1\.350 kg but the tool weighs 1\.0[45]"):
            robot.calibrate()
        assert not robot.is_connected
        status = dashboard(HOST, "fake status").split()[1:]
        assert "force" not in dict(zip(status[::2], status[1::2], strict=False)).get("motion", ""), status
    finally:
        robot.disconnect()
    assert not (tmp_path / "heavy.json").exists()
    assert not robot.is_calibrated
    robot.connect()  # force mode again, on the start pose
    try:
        end = robot.get_observation()
    finally:
        robot.disconnect()
    moved_m = np.linalg.norm([end[k] - start[k] for k in ("ee.x", "ee.y", "ee.z")])
    rotvec = ("ee.wx", "ee.wy", "ee.wz")
    turned = np.linalg.norm(
        rotation_error(rotvec_to_matrix([end[k] for k in rotvec]), rotvec_to_matrix([start[k] for k in rotvec]))
    )
    assert moved_m < 0.002 and turned < 0.01, (moved_m, turned)

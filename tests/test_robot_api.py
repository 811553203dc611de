"""The public LeRobot API of `ur5e_follower` and `ur5e_bilateral_leader` on the twin.

Schema, error handling (bad actions, the watchdog, disconnect) and the bilateral pair as `lerobot-record` drives
it: teleoperator connected first, then the robot, then obs -> action -> send_action at 50 Hz.
"""

import threading
import time

import numpy as np
import pytest
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.errors import InvalidWrenchError, TwinNotFoundError
from wrench_act.package_files import packaged_config
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig

# The dataset schema, written out independently of wrench_act.features.
STATE_KEYS = [
    "ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz",
    "ee_vel.x", "ee_vel.y", "ee_vel.z", "ee_vel.wx", "ee_vel.wy", "ee_vel.wz",
    "ft.fx", "ft.fy", "ft.fz", "ft.tx", "ft.ty", "ft.tz",
    "gripper.pos",
]  # fmt: skip
CAMERA_KEYS = ["top", "side", "wrist"]
ACTION_KEYS = ["wrench.fx", "wrench.fy", "wrench.fz", "wrench.tx", "wrench.ty", "wrench.tz", "gripper.pos"]
KD_LINEAR = 20.0  # WrenchLawGains default (Ns/m)
AT_REST_M_S = 0.002


def action(fx=0.0, fy=0.0, fz=0.0, tx=0.0, ty=0.0, tz=0.0, gripper=1.0) -> dict[str, float]:
    return dict(zip(ACTION_KEYS, map(float, (fx, fy, fz, tx, ty, tz, gripper)), strict=True))


def speed(state) -> float:
    return float(np.linalg.norm(state.tcp_twist[:3]))


# ------------------------------------------------------------------------------------------------- schema
def test_observation_features_are_19_states_then_3_cameras_of_configured_size() -> None:
    robot = UR5eFollower(UR5eFollowerConfig(camera_height=24, camera_width=40))  # no connect needed
    features = robot.observation_features
    assert list(features) == STATE_KEYS + CAMERA_KEYS
    assert all(features[k] is float for k in STATE_KEYS)
    assert all(features[k] == (24, 40, 3) for k in CAMERA_KEYS)


def test_action_features_are_the_7_wrench_action_names() -> None:
    robot = UR5eFollower(UR5eFollowerConfig())
    assert list(robot.action_features) == ACTION_KEYS
    assert all(t is float for t in robot.action_features.values())


def test_leader_action_features_equal_follower_action_features() -> None:
    leader = UR5eBilateralLeader(UR5eBilateralLeaderConfig())
    follower = UR5eFollower(UR5eFollowerConfig())
    assert leader.action_features == follower.action_features
    assert list(leader.action_features) == list(follower.action_features)


def test_get_observation_matches_features(make_follower) -> None:
    robot = make_follower(seed=0, cameras=True, camera_height=32, camera_width=48)
    obs = robot.get_observation()
    assert list(obs) == list(robot.observation_features)
    for key in STATE_KEYS:
        assert type(obs[key]) is float, f"{key} is {type(obs[key])}"
        assert np.isfinite(obs[key]), key
    for key in CAMERA_KEYS:
        image = obs[key]
        assert isinstance(image, np.ndarray) and image.dtype == np.uint8, key
        assert image.shape == (32, 48, 3), f"{key} has shape {image.shape}"
        assert image.std() > 0.0, f"{key} is a blank image"
    # Home keyframe: TCP about (0.45, 0, 0.15) m, at rest, nothing touched.
    np.testing.assert_allclose([obs["ee.x"], obs["ee.y"], obs["ee.z"]], [0.45, 0.0, 0.15], atol=0.005)
    assert 0.0 <= obs["gripper.pos"] <= 1.0


def test_send_action_returns_the_accepted_action(make_follower) -> None:
    robot = make_follower(seed=0)
    sent = robot.send_action(action(fx=100.0, fz=-5.0, gripper=1.5))
    assert list(sent) == ACTION_KEYS
    # What the safety layer lets through: fx clipped to its 30 N limit, the gripper to [0, 1].
    assert sent["wrench.fx"] <= 30.0 + 1e-9
    assert sent["wrench.fz"] == pytest.approx(-5.0)
    assert sent["gripper.pos"] == pytest.approx(1.0)


# ------------------------------------------------------------------------------------------- bad actions
def _moving(robot, fx: float = 8.0, seconds: float = 0.3) -> None:
    for _ in range(round(seconds / 0.02)):
        robot.send_action(action(fx=fx))
    assert speed(robot.arm.read_state()) > 0.03, "precondition: the TCP is moving"


def _assert_holds_zero_wrench(robot) -> None:
    """Within the watchdog timeout the previous target would still be held; after a rejected action only the
    damping -Kd * xdot may remain, and the arm must come to rest."""
    robot.arm.advance(0.04)  # < watchdog_timeout_s (0.1 s)
    state = robot.arm.read_state()
    np.testing.assert_allclose(
        state.commanded_wrench[:3], -KD_LINEAR * state.tcp_twist[:3], atol=0.3,
        err_msg="a target other than zero is still held after the rejected action",
    )  # fmt: skip
    robot.arm.advance(0.5)
    state = robot.arm.read_state()
    assert speed(state) < AT_REST_M_S, f"TCP still moving at {speed(state):.4f} m/s"
    assert np.all(np.isfinite(state.tcp_pose))


@pytest.mark.parametrize(
    ("key", "value"),
    [
        pytest.param("wrench.fy", float("nan"), id="nan_fy"),
        pytest.param("wrench.tz", float("inf"), id="inf_tz"),
        pytest.param("wrench.fz", float("-inf"), id="-inf_fz"),
        pytest.param("gripper.pos", float("nan"), id="nan_gripper"),
    ],
)
def test_nan_wrench_raises_clear_error_and_holds_zero_wrench(make_follower, key: str, value: float) -> None:
    robot = make_follower(seed=0)
    _moving(robot)
    bad = action(fx=8.0)
    bad[key] = value
    component = key.split(".")[1] if key.startswith("wrench.") else "gripper"
    with pytest.raises(InvalidWrenchError, match=component):
        robot.send_action(bad)
    _assert_holds_zero_wrench(robot)


def test_missing_action_keys_raise_and_list_expected_keys(make_follower) -> None:
    robot = make_follower(seed=0)
    _moving(robot)
    incomplete = action(fx=8.0)
    del incomplete["wrench.tz"]
    with pytest.raises(InvalidWrenchError) as info:
        robot.send_action(incomplete)
    message = str(info.value)
    assert "wrench.tz" in message
    for key in ACTION_KEYS:
        assert key in message, f"the error does not list the expected key {key}: {message}"
    _assert_holds_zero_wrench(robot)


@pytest.mark.parametrize(
    "value",
    [pytest.param("abc", id="string"), pytest.param(None, id="None"), pytest.param(np.array([1.0, 2.0]), id="array")],
)
def test_non_numeric_action_value_raises_invalid_wrench_error_and_holds_zero_wrench(make_follower, value) -> None:
    """InvalidWrenchError is documented for every malformed wrench, with the arm left commanding zero wrench."""
    robot = make_follower(seed=0)
    _moving(robot)
    bad = action(fx=8.0)
    bad["wrench.fx"] = value
    with pytest.raises(InvalidWrenchError, match="fx"):
        robot.send_action(bad)
    _assert_holds_zero_wrench(robot)


# ------------------------------------------------------------------------------------------------ watchdog
def test_watchdog_drops_to_zero_wrench_when_commands_stop(make_follower) -> None:
    robot = make_follower(seed=0)
    for _ in range(15):  # fx = +8 N for 0.3 s
        robot.send_action(action(fx=8.0))
    before = robot.arm.read_state()
    assert speed(before) > 0.05 and not before.watchdog_tripped

    robot.arm.advance(0.05)  # still within the 0.1 s timeout: the target is held
    held = robot.arm.read_state()
    assert not held.watchdog_tripped
    assert held.commanded_wrench[0] > 8.0 - KD_LINEAR * held.tcp_twist[0] - 0.5

    robot.arm.advance(0.45)  # 0.5 s without a command in all
    after = robot.arm.read_state()
    assert after.watchdog_tripped
    assert after.time_s == pytest.approx(before.time_s + 0.5, abs=1e-6), "the episode was reset, not continued"
    np.testing.assert_allclose(after.commanded_wrench[:3], -KD_LINEAR * after.tcp_twist[:3], atol=0.3)
    assert speed(after) < AT_REST_M_S, f"TCP still moving at {speed(after):.4f} m/s"
    moved = float(np.linalg.norm(after.tcp_pose[:3] - before.tcp_pose[:3]))
    assert moved < 0.02, f"TCP coasted {moved * 100:.1f} cm after the commands stopped"


# ---------------------------------------------------------------------------------------------- connection
def test_disconnect_stops_force_mode_and_rejects_further_use(make_follower) -> None:
    robot = make_follower(seed=0)
    with pytest.raises(DeviceAlreadyConnectedError):
        robot.connect()
    _moving(robot, fx=5.0)
    arm, twin = robot.arm, robot.arm.twin
    moving = speed(arm.read_state())

    robot.disconnect()

    assert not robot.is_connected
    assert not arm.is_connected
    # Leaving force mode braked the arm before the connection closed (the simulation state is left as it was).
    still = float(np.linalg.norm(twin.tcp_twist()[:3]))
    assert still < 0.25 * moving, f"TCP at {still:.4f} m/s after disconnect, {moving:.4f} m/s before"
    with pytest.raises(DeviceNotConnectedError):
        robot.send_action(action())
    with pytest.raises(DeviceNotConnectedError):
        robot.get_observation()
    with pytest.raises(DeviceNotConnectedError):
        robot.disconnect()


def test_send_action_before_connect_raises_device_not_connected() -> None:
    robot = UR5eFollower(UR5eFollowerConfig())
    with pytest.raises(DeviceNotConnectedError):
        robot.send_action(action())


# ------------------------------------------------------------------------------------------- bilateral pair
def test_leader_without_follower_raises_twin_not_found() -> None:
    teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(twin_id="test-no-follower-here"))
    teleop.connect()
    try:
        with pytest.raises(TwinNotFoundError, match="connect the follower"):
            teleop.get_action()
    finally:
        teleop.disconnect()


@pytest.mark.parametrize("seed", [0, 1])
def test_bilateral_pair(make_follower, seed: int) -> None:
    # lerobot-record connects the teleoperator first, then the robot.
    teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(seed=seed))
    teleop.connect()
    try:
        robot = make_follower(seed=seed)
        first = teleop.get_action()
        assert list(first) == ACTION_KEYS
        assert all(type(v) is float and np.isfinite(v) for v in first.values())

        inserted_at = None
        for step in range(750):  # one 15 s episode at 50 Hz
            robot.get_observation()
            act = teleop.get_action()
            assert list(act) == ACTION_KEYS and all(np.isfinite(v) for v in act.values()), act
            robot.send_action(act)
            if robot.arm.twin.is_success():
                inserted_at = (step + 1) * 0.02
                break
        assert inserted_at is not None, f"seed {seed}: the peg was not inserted within 15 s"
    finally:
        teleop.disconnect()


def test_real_arm_without_a_payload_is_refused_naming_the_field() -> None:
    """`backend=ur_rtde` with the payload left out: with six compliant axes a wrong payload drifts, so the config
    refuses to exist and names the flag to set; a payload given makes it valid."""
    from wrench_act.cameras import fake_ur_cameras
    from wrench_act.drivers.config_ur_rtde import UrRtdeSettings

    cameras = fake_ur_cameras("127.0.0.1", 32, 32)
    with pytest.raises(ValueError, match=r"--robot\.ur_rtde\.payload_mass_kg"):
        UR5eFollowerConfig(backend="ur_rtde", cameras=cameras, camera_height=32, camera_width=32)
    config = UR5eFollowerConfig(
        backend="ur_rtde",
        cameras=cameras,
        camera_height=32,
        camera_width=32,
        ur_rtde=UrRtdeSettings(payload_mass_kg=1.05, payload_cog_m=(0.0, 0.0, 0.066)),
    )
    assert config.ur_rtde.payload_mass_kg == 1.05


def test_real_arm_bring_up_without_cameras_observes_the_state_alone() -> None:
    """Before the cameras are mounted a lab checks signs, payload and TCP: `bring_up_without_cameras` lets the
    follower exist without cameras, with the state as its whole observation; without the flag the error says so."""
    from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
    from wrench_act.features import STATE_NAMES

    driver = UrRtdeSettings(payload_mass_kg=1.05)
    with pytest.raises(ValueError, match="bring_up_without_cameras"):
        UR5eFollowerConfig(backend="ur_rtde", ur_rtde=driver)
    robot = UR5eFollower(UR5eFollowerConfig(backend="ur_rtde", ur_rtde=driver, bring_up_without_cameras=True))
    assert list(robot.observation_features) == list(STATE_NAMES)


def test_only_a_recording_refuses_a_real_follower_brought_up_without_cameras(tmp_path) -> None:
    """Bring-up without cameras through the stock CLIs: lerobot-teleoperate gets past its config to the arms (no
    arm answers on 127.0.0.9, so it stops at the connection), while lerobot-record refuses in one line naming the
    cameras, before it creates a dataset."""
    from tests.cli import run_cli

    pair = [
        "--robot.type=ur5e_follower",
        "--robot.backend=ur_rtde",
        "--robot.robot_ip=127.0.0.9",
        "--robot.bring_up_without_cameras=true",
        "--robot.ur_rtde.payload_mass_kg=1.05",
        "--teleop.type=ur5e_bilateral_leader",
        "--teleop.backend=ur_rtde",
        "--teleop.leader_ip=127.0.0.9",
        "--teleop.follower_ip=127.0.0.9",
    ]
    teleoperate = run_cli("lerobot-teleoperate", *pair, timeout_s=120)
    assert teleoperate.returncode != 0
    assert "ArmConnectionLostError" in teleoperate.stdout and "would record a dataset" not in teleoperate.stdout

    root = tmp_path / "dataset"
    record = run_cli(
        "lerobot-record",
        *pair,
        "--dataset.repo_id=local/no_cameras",
        f"--dataset.root={root}",
        "--dataset.single_task=bring-up",
        timeout_s=120,
    )
    refusal = [line for line in record.stdout.splitlines() if line.startswith("ValueError: lerobot-record with")]
    assert record.returncode != 0 and len(refusal) == 1, record.stdout[-3000:]
    assert "['top', 'side', 'wrist']" in refusal[0] and "--robot.cameras" in refusal[0]
    assert not root.exists()


def test_a_recording_on_a_real_follower_without_a_saved_payload_check_is_refused_before_anything_connects(
    tmp_path,
) -> None:
    """The shipped fake-pair recording with an empty calibration folder: lerobot-record stops in one line naming
    lerobot-calibrate, before it connects an arm (none answers on 127.0.0.9) or creates a dataset, since a wrong
    payload would make every recorded wrench drift with the tool's orientation."""
    from tests.cli import run_cli

    root = tmp_path / "dataset"
    record = run_cli(
        "lerobot-record",
        f"--config_path={packaged_config('record_fake_pair.json')}",
        "--robot.robot_ip=127.0.0.9",
        f"--robot.calibration_dir={tmp_path / 'no_checks'}",
        "--teleop.leader_ip=127.0.0.9",
        "--teleop.follower_ip=127.0.0.9",
        f"--dataset.root={root}",
        timeout_s=120,
    )
    refusal = [line for line in record.stdout.splitlines() if line.startswith("wrench_act.errors.PayloadNotChecked")]
    assert record.returncode != 0 and len(refusal) == 1, record.stdout[-3000:]
    assert "lerobot-calibrate --robot.type=ur5e_follower --robot.backend=ur_rtde" in refusal[0], refusal[0]
    assert "payload_mass_kg=1.05" in refusal[0], refusal[0]
    assert "ArmConnectionLostError" not in record.stdout  # refused before any connection was tried
    assert not root.exists()


def test_twin_follower_serves_a_monitor_thread_beside_the_record_loop(make_follower) -> None:
    """A thread reading the arm's state while the record loop commands it (a monitor, a GUI, a test) takes turns
    with it, as with the real driver: the one MuJoCo state is never stepped by two threads at once, which made
    MuJoCo abort ("row 7 of efc is not an equality constraint")."""
    from wrench_act.sim.config_twin import TwinPhysics

    robot = make_follower(twin_physics=TwinPhysics(clock="wall"))
    errors: list[Exception] = []
    stop = threading.Event()

    def monitor() -> None:
        while not stop.is_set():
            try:
                robot.arm.read_state()
            except Exception as exc:  # noqa: BLE001 - what the test collects
                errors.append(exc)
                return

    thread = threading.Thread(target=monitor, daemon=True)
    thread.start()
    try:
        for _ in range(500):
            robot.send_action(action())
            time.sleep(0.001)
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert errors == []

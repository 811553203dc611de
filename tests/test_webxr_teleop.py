"""`ur5e_vr_pose` with the WebXR backend: a loopback client sending what the `teleop` package's page sends drives
the real server, the teleoperator and a twin follower in the pose action space."""

import json
import re
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.cli import free_port
from tests.webxr_page import PageStreamer
from wrench_act.drivers.webxr_controller import WebXRSettings
from wrench_act.drivers.webxr_stream import WebXRServerSettings, teleop_page_dir
from wrench_act.errors import TeleopStreamLostError
from wrench_act.features import POSE_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.config_twin import TwinPhysics
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig
from wrench_act.teleop.ur5e_vr_pose.ur5e_vr_pose import YAW_KEY

HOST = "127.0.0.91"
PERIOD_S = 0.02
# WebXR local-floor: x right, y up, z back. The operator stands at the robot's side, facing its +y.
HAND = np.array([0.0, 1.2, 0.0])
RIGHT, UP, BACK = np.eye(3)


def pose_of(action: dict[str, float]) -> np.ndarray:
    return np.array([action[n] for n in POSE_ACTION_NAMES[:6]])


def measured_pose(robot: UR5eFollower) -> np.ndarray:
    return robot.arm.read_state().tcp_pose


@pytest.fixture
def rig(tmp_path: Path, request: pytest.FixtureRequest):
    """A twin follower in the pose action space, a WebXR `ur5e_vr_pose` and the page client, torn down after."""
    twin_id = f"webxr-{request.node.name}"
    clock = getattr(request, "param", "lockstep")
    robot = UR5eFollower(
        UR5eFollowerConfig(
            action_space="pose",
            camera_height=16,
            camera_width=16,
            twin_id=twin_id,
            twin_physics=TwinPhysics(clock=clock),
        )
    )
    robot.connect()
    robot.cameras = {}
    port = free_port(HOST)
    settings = WebXRSettings(
        server=WebXRServerSettings(host=HOST, port=port, tls=False), hold_s=0.2, lost_timeout_s=1.5
    )
    config = UR5eVRPoseConfig(backend="webxr", twin_id=twin_id, webxr=settings, calibration_dir=tmp_path, id="quest")
    teleop = UR5eVRPose(config)
    parts: dict = {"robot": robot, "teleop": teleop, "url": f"ws://{HOST}:{port}/ws", "dir": tmp_path}
    yield parts
    if parts.get("page") is not None:
        parts["page"].close()
    if teleop.is_connected:
        teleop.disconnect()
    robot.disconnect()


def connect_and_calibrate(rig: dict) -> PageStreamer:
    """Connect the teleoperator while the page runs the printed calibration: grip, 15 cm to the operator's right
    (the robot's +x), release."""
    teleop = rig["teleop"]
    connecting = threading.Thread(target=teleop.connect)
    connecting.start()
    page = rig["page"] = PageStreamer(rig["url"])
    page.set(position=HAND, move=False)
    time.sleep(0.1)
    page.move_to(HAND + 0.15 * RIGHT, 0.3, move=True)
    time.sleep(0.4)
    page.set(position=HAND + 0.15 * RIGHT, move=False)
    connecting.join(timeout=10.0)
    assert not connecting.is_alive() and teleop.is_connected
    return page


def step(rig: dict, seconds: float) -> dict[str, float]:
    """Run the record loop's two calls at 50 Hz for `seconds`; the last action."""
    for _ in range(max(1, round(seconds / PERIOD_S))):
        action = rig["teleop"].get_action()
        rig["robot"].send_action(action)
        time.sleep(PERIOD_S)
    return action


def test_page_still_sends_the_fields_the_server_reads() -> None:
    page = (teleop_page_dir() / "index.html").read_text()
    assert re.search(r"type:\s*'pose'", page) and "/ws`" in page
    for field in ("position", "orientation", "move", "gripper", "scale"):
        assert re.search(rf"\b{field}:", page), field
    assert "'close' : 'open'" in page


def test_calibration_is_saved_and_forward_motion_moves_the_arm_along_base_y(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    yaw = json.loads((rig["dir"] / "quest.json").read_text())[YAW_KEY]
    assert yaw == pytest.approx(np.pi / 2, abs=0.02)

    robot = rig["robot"]
    start = measured_pose(robot)
    first = pose_of(step(rig, 0.1))
    np.testing.assert_allclose(first[:3], start[:3], atol=1e-3)  # the target starts where the arm is
    page.set(move=True)
    step(rig, 0.1)
    page.move_to(HAND + 0.15 * RIGHT - 0.03 * BACK, 0.3, move=True)  # 3 cm forward: the robot's +y
    action = step(rig, 1.5)
    np.testing.assert_allclose(pose_of(action)[:3] - first[:3], [0.0, 0.03, 0.0], atol=2e-3)
    moved = measured_pose(robot)[:3] - start[:3]
    np.testing.assert_allclose(moved, [0.0, 0.03, 0.0], atol=4e-3)  # the impedance law took the arm there


def test_released_clutch_holds_the_arm_still_while_the_hand_moves(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    held = pose_of(step(rig, 0.2))
    start = measured_pose(rig["robot"])
    page.move_to(HAND + 0.2 * UP - 0.2 * BACK, 0.4, move=False)
    action = step(rig, 0.6)
    np.testing.assert_allclose(pose_of(action), held, atol=1e-12)
    assert np.linalg.norm(measured_pose(rig["robot"])[:3] - start[:3]) < 1e-3


def test_trigger_toggle_closes_the_gripper(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    assert step(rig, 0.1)["gripper.pos"] == 0.0
    page.set(gripper="close")
    time.sleep(0.1)
    assert step(rig, 0.1)["gripper.pos"] == 1.0


@pytest.mark.parametrize("rig", ["wall"], indirect=True)
def test_stalled_stream_releases_the_arm_to_damping_and_resumes_without_a_jump(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    page.set(move=True)
    step(rig, 0.1)
    page.move_to(HAND + 0.15 * RIGHT - 0.02 * BACK, 0.2, move=True)
    before = pose_of(step(rig, 0.4))
    page.pause()
    started = time.monotonic()
    held = pose_of(rig["teleop"].get_action())  # within hold_s: the last target, at once
    assert time.monotonic() - started < 0.1
    np.testing.assert_allclose(held, before, atol=2e-3)
    result: dict = {}
    blocked = threading.Thread(target=lambda: result.update(action=rig["teleop"].get_action()))
    time.sleep(0.3)  # past hold_s: the next get_action waits for the stream
    blocked.start()
    time.sleep(0.5)
    assert blocked.is_alive(), "get_action returned a target from a stale stream"
    # lerobot-record's loop is blocked too, so the follower gets no target: its watchdog leaves only damping.
    assert rig["robot"].arm.read_state().watchdog_tripped
    page.resume()
    blocked.join(timeout=2.0)
    assert not blocked.is_alive()
    np.testing.assert_allclose(pose_of(result["action"])[:3], measured_pose(rig["robot"])[:3], atol=1e-3)
    assert rig["teleop"].controller.releases == 1


def test_lost_stream_is_a_clear_error_after_its_timeout(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    step(rig, 0.1)
    page.pause()
    time.sleep(0.3)
    started = time.monotonic()
    with pytest.raises(TeleopStreamLostError, match="lost_timeout_s"):
        rig["teleop"].get_action()
    assert 1.4 < time.monotonic() - started < 3.0


def test_malformed_messages_are_counted_and_the_stream_goes_on(rig: dict) -> None:
    page = connect_and_calibrate(rig)
    page.pause()
    server = rig["teleop"].controller.server
    for text in ("not json", '{"type": "pose", "data": {"position": {"x": 1}}}', '{"type": "pose", "data": 3}'):
        page.send_raw(text)
    nan = '{"type":"pose","data":{"position":{"x":NaN,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}}'
    page.send_raw(nan)
    page.resume()
    time.sleep(0.2)
    assert server.bad_messages == 4
    assert np.all(np.isfinite(pose_of(step(rig, 0.1))))


def test_lerobot_calibrate_flow_saves_a_calibration_that_a_later_session_uses(rig: dict) -> None:
    """What lerobot-calibrate does: connect(calibrate=False), calibrate(), disconnect; the next connect reads it."""
    teleop = rig["teleop"]
    teleop.connect(calibrate=False)
    assert not teleop.is_calibrated
    page = rig["page"] = PageStreamer(rig["url"])
    page.set(position=HAND, move=False)
    calibrating = threading.Thread(target=teleop.calibrate)
    calibrating.start()
    time.sleep(0.1)
    page.move_to(HAND - 0.15 * BACK, 0.3, move=True)  # the robot's +x straight ahead: yaw 0
    time.sleep(0.4)
    page.set(move=False)
    calibrating.join(timeout=10.0)
    teleop.disconnect()
    later = UR5eVRPose(teleop.config)
    assert later.is_calibrated and later.yaw_rad == pytest.approx(0.0, abs=0.02)


def test_a_second_page_is_refused_while_one_streams(rig: dict) -> None:
    """Only one source drives the arm: another device opening the page cannot inject poses."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    page = connect_and_calibrate(rig)
    server = rig["teleop"].controller.server
    with connect(rig["url"], open_timeout=2.0) as intruder:
        with pytest.raises(ConnectionClosed) as closed:
            intruder.recv(timeout=2.0)
    assert closed.value.rcvd is not None and closed.value.rcvd.code == 1008
    assert server.pages_refused == 1 and server.pages_connected == 1
    page.set(move=True)
    assert np.all(np.isfinite(pose_of(step(rig, 0.1))))

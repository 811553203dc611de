"""The pose action space: TCP pose targets executed by the Cartesian impedance law on force mode."""

import numpy as np
import pytest

from wrench_act.errors import InvalidWrenchError
from wrench_act.features import POSE_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig


def _pose_follower(seed: int = 0, twin_id: str = "pose") -> UR5eFollower:
    robot = UR5eFollower(
        UR5eFollowerConfig(seed=seed, action_space="pose", camera_height=16, camera_width=16, twin_id=twin_id)
    )
    robot.connect()
    robot.cameras = {}
    return robot


def _pose_action(pose: np.ndarray) -> dict[str, float]:
    return dict(zip(POSE_ACTION_NAMES, [*pose.tolist(), 1.0], strict=True))


def test_pose_action_features_are_the_seven_pose_names() -> None:
    robot = UR5eFollower(UR5eFollowerConfig(action_space="pose"))
    assert list(robot.action_features) == list(POSE_ACTION_NAMES)


def test_free_space_pose_target_is_reached_and_held() -> None:
    robot = _pose_follower()
    try:
        start = np.array([robot.get_observation()[n] for n in POSE_ACTION_NAMES[:6]])
        target = start + np.array([0.03, -0.02, 0.02, 0.0, 0.0, 0.0])
        for _ in range(100):  # 2 s
            robot.send_action(_pose_action(target))
        obs = robot.get_observation()
        reached = np.array([obs[n] for n in POSE_ACTION_NAMES[:3]])
        assert np.linalg.norm(reached - target[:3]) < 0.002
        assert np.linalg.norm([obs["ee_vel.x"], obs["ee_vel.y"], obs["ee_vel.z"]]) < 0.003
    finally:
        robot.disconnect()


def test_pose_target_inside_a_surface_presses_with_stiffness_times_offset() -> None:
    """Aiming 2 cm into the block top: the impedance spring presses Kp * 0.02 m = 10 N (Kp = 500 N/m)."""
    robot = _pose_follower(seed=0)
    try:
        obs = robot.get_observation()
        pose = np.array([obs[n] for n in POSE_ACTION_NAMES[:6]])
        side = pose.copy()
        side[1] += 0.025  # over the block's top, beside its hole (hole half-width 10.5 mm)
        for _ in range(60):
            robot.send_action(_pose_action(side))
        goal = robot.arm.twin.goal()
        tip_below_tcp = robot.get_observation()["ee.z"] - goal["peg_tip"][2]
        press = side.copy()
        press[2] = goal["hole_top"][2] + tip_below_tcp - 0.02
        for _ in range(125):
            robot.send_action(_pose_action(press))
        readings = []
        for _ in range(25):  # mean over the last 0.5 s, held on the surface
            robot.send_action(_pose_action(press))
            readings.append(robot.get_observation()["ft.fz"])
        fz = float(np.mean(readings))
        assert fz == pytest.approx(-10.0, rel=0.1)
    finally:
        robot.disconnect()


def test_non_finite_pose_target_raises_and_leaves_only_damping() -> None:
    robot = _pose_follower()
    try:
        bad = _pose_action(np.array([0.45, 0.0, np.nan, 0.0, 0.0, 0.0]))
        with pytest.raises(InvalidWrenchError, match="ee.z"):
            robot.send_action(bad)
        robot.arm.advance(0.5)
        assert np.allclose(robot.arm.read_state().commanded_wrench, 0.0, atol=0.05)
    finally:
        robot.disconnect()


@pytest.mark.parametrize("seed", [0, 7])
def test_vr_operator_inserts_the_peg_through_the_impedance_controller(seed: int) -> None:
    twin_id = f"vr-{seed}"
    teleop = UR5eVRPose(UR5eVRPoseConfig(seed=seed, twin_id=twin_id))
    teleop.connect()
    robot = _pose_follower(seed=seed, twin_id=twin_id)
    try:
        for _ in range(15 * 50):
            robot.get_observation()
            robot.send_action(teleop.get_action())
            if robot.arm.twin.is_success():
                break
        assert robot.arm.twin.is_success()
    finally:
        robot.disconnect()
        teleop.disconnect()

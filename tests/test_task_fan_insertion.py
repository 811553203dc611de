"""Fan insertion: aligned, the prongs slide over the rib and seat; misaligned, they jam on its edge."""

import numpy as np
import pytest

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.operators import make_operator
from wrench_act.sim.operators.base import OperatorInput
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig


def _mount(aim_offset_x_m: float, seed: int = 2) -> UR5eFollower:
    """The bilateral strategy, aiming the part `aim_offset_x_m` across the rib from its true place."""
    robot = UR5eFollower(
        UR5eFollowerConfig(
            task="fan_insertion", seed=seed, camera_height=16, camera_width=16, twin_id=f"fan-{aim_offset_x_m}"
        )
    )
    robot.connect()
    robot.cameras = {}
    operator = make_operator("fan_insertion", seed=seed)
    twin = robot.arm.twin
    for _ in range(900):
        s = robot.arm.read_state()
        goal = twin.goal()
        goal["place"] = goal["place"] + np.array([aim_offset_x_m, 0.0, 0.0])
        wrench, gripper = operator.act(OperatorInput(twin.time_s, s.tcp_pose, s.tcp_twist, s.tcp_wrench, goal))
        robot.arm.command_wrench(wrench, gripper)
        if twin.is_success():
            break
    return robot


def test_aligned_part_slides_over_the_rib_and_is_mounted() -> None:
    robot = _mount(0.0)
    assert robot.arm.twin.is_success()
    robot.disconnect()


def test_part_misaligned_by_2_mm_jams_on_the_rib_edge() -> None:
    robot = _mount(0.002)
    twin = robot.arm.twin
    goal = twin.goal()
    assert not twin.is_success()
    # A prong stands on the rib's top (8 mm above the casing) instead of the casing.
    assert goal["part_bottom"][2] - goal["place"][2] == pytest.approx(0.008, abs=0.002)
    robot.disconnect()


@pytest.mark.parametrize("style", ["bilateral", "vr"])
def test_both_operator_styles_mount_the_fan(style: str) -> None:
    twin_id = f"fan-op-{style}"
    robot = UR5eFollower(
        UR5eFollowerConfig(
            task="fan_insertion",
            seed=6,
            camera_height=16,
            camera_width=16,
            action_space="wrench" if style == "bilateral" else "pose",
            twin_id=twin_id,
        )
    )
    teleop = (
        UR5eBilateralLeader(UR5eBilateralLeaderConfig(task="fan_insertion", seed=6, twin_id=twin_id))
        if style == "bilateral"
        else UR5eVRPose(UR5eVRPoseConfig(task="fan_insertion", seed=6, twin_id=twin_id))
    )
    teleop.connect()
    robot.connect()
    robot.cameras = {}
    for _ in range(1000):
        robot.get_observation()
        robot.send_action(teleop.get_action())
        if robot.arm.twin.is_success():
            break
    assert robot.arm.twin.is_success()
    robot.disconnect()
    teleop.disconnect()

"""Fan insertion: aligned, the prongs slide over the rib and seat; misaligned, they jam on its edge."""

import numpy as np
import pytest

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.operators import make_operator
from wrench_act.sim.operators.base import OperatorInput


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

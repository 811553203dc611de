"""Peg insertion's success rule: a seated peg succeeds; a peg pressed beside the hole does not."""

import numpy as np

from wrench_act.features import WRENCH_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig


def _follower(seed: int, twin_id: str) -> UR5eFollower:
    robot = UR5eFollower(UR5eFollowerConfig(seed=seed, camera_height=16, camera_width=16, twin_id=twin_id))
    robot.connect()
    robot.cameras = {}
    return robot


def test_peg_pressed_beside_the_hole_is_not_inserted() -> None:
    """Misalignment: 12 N on the block 2 cm from the hole for 3 s never counts as inserted."""
    robot = _follower(seed=1, twin_id="peg-beside")
    twin = robot.arm.twin
    hole = twin.goal()["hole_top"]
    for _ in range(150):
        tip = twin.goal()["peg_tip"]
        lateral = 300.0 * (hole[:2] + np.array([0.02, 0.0]) - tip[:2])
        wrench = [*np.clip(lateral, -6, 6), -12.0, 0.0, 0.0, 0.0, 1.0]
        robot.send_action(dict(zip(WRENCH_ACTION_NAMES, wrench, strict=True)))
    assert robot.get_observation()["ft.fz"] < -10.0  # it is pressing on the block top
    assert twin.task.insertion_depth_m(twin.data) < 0.001 and not twin.is_success()
    robot.disconnect()

"""Peg insertion's success rule: a seated peg succeeds; a peg pressed beside the hole does not."""

import numpy as np

from tests.operator_drive import drive_bilateral
from wrench_act.features import WRENCH_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.tasks.peg_insertion import PegInsertionParams


def test_peg_pressed_beside_the_hole_is_not_inserted() -> None:
    """Misalignment: 12 N on the block 2 cm from the hole for 3 s never counts as inserted."""
    robot = UR5eFollower(UR5eFollowerConfig(seed=1, camera_height=16, camera_width=16, twin_id="peg-beside"))
    robot.connect()
    robot.cameras = {}
    try:
        twin = robot.arm.twin
        hole = twin.goal()["hole_top"]
        for _ in range(150):
            tip = twin.goal()["peg_tip"]
            lateral = 300.0 * (hole[:2] + np.array([0.02, 0.0]) - tip[:2])
            wrench = [*np.clip(lateral, -6, 6), -12.0, 0.0, 0.0, 0.0, 1.0]
            robot.send_action(dict(zip(WRENCH_ACTION_NAMES, wrench, strict=True)))
        assert robot.get_observation()["ft.fz"] < -10.0  # it is pressing on the block top
        assert twin.task.insertion_depth_m(twin.data) < 0.001 and not twin.is_success()
    finally:
        robot.disconnect()


def test_peg_seated_in_the_hole_is_inserted() -> None:
    """The bilateral strategy seats the peg: success comes with the tip 20 mm down and within 2 mm of the axis."""
    rule = PegInsertionParams()
    robot = drive_bilateral("peg_insertion", seed=3, steps=500)
    try:
        twin = robot.arm.twin
        tip, hole = twin.goal()["peg_tip"], twin.goal()["hole_top"]
        assert twin.is_success()
        assert twin.task.insertion_depth_m(twin.data) >= rule.success_depth_m == 0.020
        assert np.linalg.norm(tip[:2] - hole[:2]) <= rule.lateral_tolerance_m == 0.002
    finally:
        robot.disconnect()

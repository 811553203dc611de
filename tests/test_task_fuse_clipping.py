"""Fuse clipping's rule: picked with a real friction grasp, snapped by a firm push, seated and released."""

import pytest

from tests.operator_drive import drive_bilateral
from wrench_act.robots.ur5e_follower import UR5eFollower


def _run_bilateral(press_force_n: float, seed: int = 1, steps: int = 900) -> UR5eFollower:
    return drive_bilateral("fuse_clipping", seed, steps, {"press_force_n": press_force_n, "aim_noise_m": 0.0})


def test_a_firm_push_snaps_the_clip_and_the_released_fuse_counts() -> None:
    robot = _run_bilateral(press_force_n=25.0)
    twin = robot.arm.twin
    assert twin.task.snapped and twin.is_success()
    outcome = twin.outcome()
    assert outcome["snapped"] == 1.0 and outcome["held"] == 0.0
    assert outcome["seat_xy_error_mm"] <= 5.0 and abs(outcome["seat_z_error_mm"]) <= 2.0
    robot.disconnect()


def test_a_gentle_push_leaves_the_fuse_on_the_unsnapped_clip() -> None:
    robot = _run_bilateral(press_force_n=8.0, steps=800)
    twin = robot.arm.twin
    goal = twin.goal()
    assert not twin.task.snapped and not twin.is_success()
    assert goal["part_bottom"][2] - goal["place"][2] == pytest.approx(0.006, abs=0.0015)  # resting on the clip plate
    assert twin.outcome()["snapped"] == 0.0 and twin.outcome()["seat_z_error_mm"] == pytest.approx(6.0, abs=1.5)
    robot.disconnect()


def test_a_fuse_still_held_in_the_gripper_does_not_count() -> None:
    robot = _run_bilateral(press_force_n=25.0)
    twin = robot.arm.twin
    twin.task.snapped = True
    # Close the gripper on the seated fuse again: held, so not a success even though it is clipped.
    for _ in range(30):
        robot.arm.command_wrench([0.0] * 6, 1.0)
    assert twin.task.is_held(twin.model, twin.data)
    assert not twin.is_success()
    robot.disconnect()

"""Connector insertion's latch: a gentle push stops at the detent, a firm push snaps it and seats the plug."""

import pytest

from tests.operator_drive import drive_bilateral
from wrench_act.robots.ur5e_follower import UR5eFollower


def _push(insert_force_n: float, seed: int = 2) -> UR5eFollower:
    """The bilateral strategy with a given insertion force, for up to 6 s."""
    return drive_bilateral("connector_insertion", seed, 300, {"insert_force_n": insert_force_n})


def test_gentle_push_stops_at_the_detent_and_fails() -> None:
    robot = _push(insert_force_n=10.0)
    task, twin = robot.arm.twin.task, robot.arm.twin
    assert not task.latched and not twin.is_success()
    # Held on the detent plate, 8 mm below the entrance.
    assert task.insertion_depth_m(twin.data) == pytest.approx(0.008, abs=0.0015)
    assert twin.outcome()["latched"] == 0.0 and twin.outcome()["insertion_depth_mm"] == pytest.approx(8.0, abs=1.5)
    robot.disconnect()


def test_firm_push_snaps_the_latch_and_seats_the_plug() -> None:
    robot = _push(insert_force_n=28.0)
    task, twin = robot.arm.twin.task, robot.arm.twin
    assert task.latched and twin.is_success()
    assert task.insertion_depth_m(twin.data) >= 0.025
    robot.disconnect()

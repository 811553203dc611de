"""Fan insertion: aligned, the prongs slide over the rib and seat; misaligned, they jam on its edge."""

import numpy as np
import pytest

from tests.operator_drive import drive_bilateral
from wrench_act.robots.ur5e_follower import UR5eFollower


def _mount(aim_offset_x_m: float, seed: int = 2) -> UR5eFollower:
    """The bilateral strategy, aiming the part `aim_offset_x_m` across the rib from its true place, with neither
    the person's aim error nor their search on the rib (the scene's contact, not the strategy, is tested)."""

    def misaim(goal: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {**goal, "place": goal["place"] + np.array([aim_offset_x_m, 0.0, 0.0])}

    exact = {"aim_noise_m": 0.0, "entry_search": None}
    return drive_bilateral("fan_insertion", seed, 900, exact, edit_goal=misaim)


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
    assert twin.outcome()["seat_z_error_mm"] == pytest.approx(8.0, abs=2.0)  # the log says where it jammed
    robot.disconnect()

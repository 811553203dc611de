"""Pen writing's success rule: a line drawn inside the force band succeeds; too light or too hard does not."""

import pytest

from wrench_act.features import WRENCH_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig


def _draw(press_n: float, task: str = "pen_writing", seed: int = 0) -> UR5eFollower:
    """Touch down on the paper, then press with `press_n` while pushing the pen along +x for 4 s."""
    robot = UR5eFollower(
        UR5eFollowerConfig(task=task, seed=seed, camera_height=16, camera_width=16, twin_id=f"pen-{press_n}-{task}")
    )
    robot.connect()
    robot.cameras = {}
    for fz, fx, steps in ((-1.0, 0.0, 250), (-press_n, 1.0 + 0.3 * press_n, 200)):
        for _ in range(steps):
            robot.send_action(dict(zip(WRENCH_ACTION_NAMES, [fx, 0.0, fz, 0.0, 0.0, 0.0, 1.0], strict=True)))
    return robot


def test_line_drawn_with_light_pressure_is_a_success() -> None:
    robot = _draw(press_n=3.0)
    task = robot.arm.twin.task
    assert task.line_length_m >= 0.05 and not task.punctured and robot.arm.twin.is_success()
    robot.disconnect()


def test_pressing_too_hard_punctures_the_cardboard_and_fails() -> None:
    robot = _draw(press_n=20.0)
    task = robot.arm.twin.task
    assert task.punctured and not robot.arm.twin.is_success()
    outcome = robot.arm.twin.outcome()
    assert outcome["punctured"] == 1.0 and outcome["max_pen_force_n"] > task.params.puncture_force_n
    robot.disconnect()


def test_too_little_force_leaves_no_line() -> None:
    robot = _draw(press_n=0.3)
    task = robot.arm.twin.task
    assert task.line_length_m < 0.01 and not robot.arm.twin.is_success()
    assert robot.arm.twin.outcome()["line_length_mm"] < 10.0
    robot.disconnect()


def test_raised_variant_lifts_the_paper_by_2_5_cm() -> None:
    nominal, raised = _draw(0.0, "pen_writing"), _draw(0.0, "pen_writing_raised")
    dz = raised.arm.twin.goal()["paper_top"][2] - nominal.arm.twin.goal()["paper_top"][2]
    assert dz == pytest.approx(0.025, abs=1e-9)
    nominal.disconnect()
    raised.disconnect()

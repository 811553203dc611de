"""Shared fixtures: connected follower twins that are always disconnected again."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Callable, Iterator

import pytest

from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig


@pytest.fixture
def make_follower() -> Iterator[Callable[..., UR5eFollower]]:
    """Factory: `make_follower(seed=0, cameras=False, **config_fields)` -> a connected `UR5eFollower`.

    Images are 32 x 32 unless the config fields say otherwise; with `cameras=False` the cameras are dropped after
    connect so that `get_observation` only reads the state (fast). Every follower is disconnected at teardown.
    """
    robots: list[UR5eFollower] = []

    def _make(seed: int = 0, cameras: bool = False, **fields) -> UR5eFollower:
        fields.setdefault("camera_height", 32)
        fields.setdefault("camera_width", 32)
        robot = UR5eFollower(UR5eFollowerConfig(seed=seed, **fields))
        robot.connect()
        if not cameras:
            robot.cameras = {}
        robots.append(robot)
        return robot

    yield _make
    for robot in robots:
        if robot.is_connected:
            robot.disconnect()

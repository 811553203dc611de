"""The twin's cameras rendered off the control loop: each observation shows the previous observation's state, the
same images as rendering in the loop one step later, and a new episode never shows the previous one's scene."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import threading

import numpy as np

from wrench_act.features import CAMERA_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.config_twin import TwinPhysics

H, W = 48, 64
PUSH = {
    "wrench.fx": 6.0,
    "wrench.fy": -4.0,
    "wrench.fz": -8.0,
    "wrench.tx": 0.0,
    "wrench.ty": 0.0,
    "wrench.tz": 0.0,
    "gripper.pos": 0.0,
}


def _follower(background: bool, twin_id: str) -> UR5eFollower:
    robot = UR5eFollower(
        UR5eFollowerConfig(
            seed=5,
            camera_height=H,
            camera_width=W,
            twin_id=twin_id,
            twin_physics=TwinPhysics(render_in_background=background),
        )
    )
    robot.connect()
    return robot


def _images(obs: dict) -> dict[str, np.ndarray]:
    return {name: obs[name] for name in CAMERA_NAMES}


def test_background_frames_are_the_in_loop_frames_of_the_previous_observation() -> None:
    in_loop, background = _follower(False, "bg-sync"), _follower(True, "bg-thread")
    try:
        loop_frames, bg_frames = [], []
        for _ in range(6):  # the arm moves under the push: every step's images differ
            loop_obs, bg_obs = in_loop.get_observation(), background.get_observation()
            assert loop_obs["ee.x"] == bg_obs["ee.x"], "the same physics in both"
            loop_frames.append(_images(loop_obs))
            bg_frames.append(_images(bg_obs))
            in_loop.send_action(PUSH)
            background.send_action(PUSH)
        for name in CAMERA_NAMES:
            np.testing.assert_array_equal(bg_frames[0][name], loop_frames[0][name])  # an episode's first
            for k in range(1, 6):
                np.testing.assert_array_equal(bg_frames[k][name], loop_frames[k - 1][name], err_msg=f"{name} {k}")
        assert not np.array_equal(loop_frames[5]["side"], loop_frames[1]["side"]), "the arm moved on camera"

        # A new scene: its first observation shows itself, not the last state of the episode before.
        in_loop.reset_scene(11)
        background.reset_scene(11)
        fresh_loop, fresh_bg = _images(in_loop.get_observation()), _images(background.get_observation())
        for name in CAMERA_NAMES:
            np.testing.assert_array_equal(fresh_bg[name], fresh_loop[name])
    finally:
        in_loop.disconnect()
        background.disconnect()


def test_disconnect_stops_the_camera_thread() -> None:
    robot = _follower(True, "bg-close")
    robot.get_observation()
    assert any(t.name == "twin cameras" for t in threading.enumerate())
    robot.disconnect()
    assert not any(t.name == "twin cameras" for t in threading.enumerate())

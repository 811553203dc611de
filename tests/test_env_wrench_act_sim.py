"""`wrench_act_sim`: the env is the robot's twin, observation for observation."""

import json

import numpy as np
import pytest

from wrench_act.envs import WrenchActSimEnvConfig
from wrench_act.features import CAMERA_NAMES, STATE_NAMES, WRENCH_ACTION_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig

H, W = 32, 48


def _actions(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    wrench = rng.normal(0.0, [4, 4, 4, 0.2, 0.2, 0.2], size=(n, 6))
    return np.concatenate([wrench, np.ones((n, 1))], axis=1)


def test_env_features_map_onto_the_recorded_dataset_feature_names() -> None:
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W)
    robot_features = UR5eFollower(UR5eFollowerConfig(camera_height=H, camera_width=W)).observation_features
    assert cfg.features_map["agent_pos"] == "observation.state"
    assert cfg.features["agent_pos"].shape == (len(STATE_NAMES),) == (sum(v is float for v in robot_features.values()),)
    for cam in CAMERA_NAMES:
        assert cfg.features_map[f"pixels/{cam}"] == f"observation.images.{cam}"
        assert cfg.features[f"pixels/{cam}"].shape == robot_features[cam]
    assert cfg.features["action"].shape == (len(WRENCH_ACTION_NAMES),)


def test_env_and_robot_observe_the_same_state_and_images_for_the_same_seed_and_actions() -> None:
    seed, actions = 5, _actions(40)
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W)
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    robot = UR5eFollower(UR5eFollowerConfig(seed=seed, camera_height=H, camera_width=W, twin_id="equality"))
    robot.connect()
    try:
        env_obs, _ = vec.reset(seed=[seed])
        for k, action in enumerate(actions):
            robot_obs = robot.get_observation()
            robot_state = np.array([robot_obs[name] for name in STATE_NAMES], dtype=np.float32)
            np.testing.assert_allclose(env_obs["agent_pos"][0], robot_state, rtol=0, atol=1e-6, err_msg=f"step {k}")
            for cam in CAMERA_NAMES:
                np.testing.assert_array_equal(env_obs["pixels"][cam][0], robot_obs[cam], err_msg=f"{cam} at step {k}")
            robot.send_action(dict(zip(WRENCH_ACTION_NAMES, action.tolist(), strict=True)))
            env_obs, *_ = vec.step(action[None, :])
    finally:
        robot.disconnect()
        vec.close()


def test_env_episode_log_records_success_and_99th_percentile_contact_force(tmp_path) -> None:
    log = tmp_path / "episodes.jsonl"
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W, episode_length=200, episode_log=str(log))
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    vec.reset(seed=[4])  # the peg comes down flat on the block's top, 16 mm clear of the hole's edge
    press_down = np.array([[0.0, 0.0, -15.0, 0.0, 0.0, 0.0, 1.0]])
    done = False
    while not done:
        _, _, terminated, truncated, info = vec.step(press_down)
        done = bool(terminated[0] or truncated[0])
    vec.close()
    (record,) = [json.loads(line) for line in log.read_text().splitlines()]
    assert record["seed"] == 4 and record["steps"] == 200 and record["success"] is False
    # Pressing the peg onto the block with 15 N for 4 s: the sustained near-peak force is the commanded 15 N,
    # while the single-sample impact spike on touching the block (0.1 m/s) is what p99 is meant to ignore.
    assert record["p99_force_n"] == pytest.approx(15.0, rel=0.15)
    assert record["max_force_n"] > 1.5 * record["p99_force_n"]
    # Where it failed, in the task's terms: the tip rests on the block's top (the hole's entrance height), beside
    # the hole.
    assert record["outcome"]["insertion_depth_mm"] == pytest.approx(0.0, abs=1.0)
    assert record["outcome"]["lateral_error_mm"] > 16.0


def test_the_step_log_follows_the_peg_from_above_the_block_down_onto_it(tmp_path) -> None:
    """`step_log` records every step of an episode: the action taken, what the arm measured and where the task's
    objects are, so a failed rollout can be read step by step."""
    log = tmp_path / "steps.jsonl"
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W, episode_length=150, step_log=str(log))
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    press_down = np.array([[0.0, 0.0, -15.0, 0.0, 0.0, 0.0, 1.0]])
    try:
        vec.reset(seed=[4])  # the peg comes down flat on the block's top, 16 mm clear of the hole's edge
        for _ in range(150):
            vec.step(press_down)
    finally:
        vec.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["step"] for r in records] == list(range(1, 151)) and {r["seed"] for r in records} == {4}
    assert all(r["action"] == press_down[0].tolist() for r in records)
    first, last = records[0], records[-1]
    height_above_hole_m = [r["goal"]["peg_tip"][2] - r["goal"]["hole_top"][2] for r in (first, last)]
    assert height_above_hole_m[0] > 0.01  # starts well above the block
    assert height_above_hole_m[1] == pytest.approx(0.0, abs=1e-3)  # ends on its top
    assert abs(last["tcp_wrench"][2]) == pytest.approx(15.0, rel=0.1)  # pressing with the commanded 15 N
    assert last["outcome"]["lateral_error_mm"] > 16.0


@pytest.mark.parametrize("task", ["fuse_clipping", "fan_insertion"])
def test_the_step_log_records_a_pick_and_place_task_s_done_flag(tmp_path, task: str) -> None:
    """The pick-and-place goals carry a flag (the clip snapped, the prongs seated) beside their positions: the
    step log keeps it a flag."""
    log = tmp_path / "steps.jsonl"
    cfg = WrenchActSimEnvConfig(task=task, camera_height=H, camera_width=W, episode_length=3, step_log=str(log))
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    try:
        vec.reset(seed=[0])
        for _ in range(3):
            vec.step(np.zeros((1, 7)))
    finally:
        vec.close()
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 3
    assert all(r["goal"]["done"] is False for r in records)
    assert len(records[0]["goal"]["part_bottom"]) == 3


def test_a_batch_runs_each_seeded_episode_once_and_no_unseeded_episode_after_it(tmp_path) -> None:
    """lerobot-eval steps a batch until its slowest episode ends: a finished sub-env stays frozen (no autoreset
    into an unseeded episode that would land in the episode log) until the next rollout's reset."""
    from lerobot.envs.utils import NEW_ROLLOUT_OPTION

    log = tmp_path / "episodes.jsonl"
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W, episode_length=3, episode_log=str(log))
    vec = cfg.create_envs(2)["wrench_act_sim"][0]
    hold = np.zeros((2, 7))
    try:
        for seeds in ([7, 8], [9, 10]):
            vec.reset(seed=seeds, options={NEW_ROLLOUT_OPTION: True})
            for _ in range(8):  # past two episode lengths
                vec.step(hold)
    finally:
        vec.close()
    assert [json.loads(line)["seed"] for line in log.read_text().splitlines()] == [7, 8, 9, 10]


def test_env_rejects_actions_of_the_wrong_size() -> None:
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W)
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    vec.reset(seed=[0])
    with pytest.raises(ValueError, match="7-D action"):
        vec.step(np.zeros((1, 6)))
    vec.close()


def test_unknown_task_lists_the_available_ones() -> None:
    with pytest.raises(ValueError, match="peg_insertion"):
        WrenchActSimEnvConfig(task="juggling")


def test_non_finite_gripper_command_is_rejected_and_holds_zero_wrench() -> None:
    """The env path has no robot-side parsing: the backend itself must refuse a NaN gripper command."""
    from wrench_act.errors import InvalidWrenchError

    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W)
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    vec.reset(seed=[0])
    vec.step(np.array([[8.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]))
    with pytest.raises(InvalidWrenchError, match="gripper"):
        vec.step(np.array([[8.0, 0.0, 0.0, 0.0, 0.0, 0.0, np.nan]]))
    arm = vec.envs[0].unwrapped._arm
    arm.advance(0.04)
    assert np.isfinite(arm.twin.data.ctrl).all()
    assert abs(arm.read_state().commanded_wrench[0]) < 2.0  # the 8 N target is gone; only damping remains
    vec.close()

"""The follower twin as a gymnasium env: the same twin, force-mode law and safety layer as `ur5e_follower`."""

import json
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from wrench_act.backends import make_follower_backend
from wrench_act.envs.config_wrench_act_sim import WrenchActSimEnvConfig
from wrench_act.errors import SafetyFaultError
from wrench_act.features import CAMERA_NAMES, STATE_NAMES, action_names
from wrench_act.observation import state_vector
from wrench_act.sim.follower_arm import TwinFollowerArm
from wrench_act.stats import force_percentile


def _rounded(value: np.ndarray) -> list | bool | float:
    """A goal entry for the step log: positions to 0.01 mm, flags (the task's `done`) as they are."""
    array = np.asarray(value)
    return array.tolist() if array.dtype == bool else np.round(array, 5).tolist()


class WrenchActSimEnv(gym.Env):
    """One twin episode per reset. Observation: {"agent_pos": (19,), "pixels": {top, side, wrist}}, and with
    `oracle_state` also "environment_state": the task's object positions (m, base frame)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, config: WrenchActSimEnvConfig) -> None:
        self.config = config
        self.metadata = {**self.metadata, "render_fps": config.fps}
        self.task_description = None
        h, w = config.camera_height, config.camera_width
        self.observation_space = gym.spaces.Dict(
            {
                "agent_pos": gym.spaces.Box(-np.inf, np.inf, shape=(len(STATE_NAMES),), dtype=np.float32),
                "pixels": gym.spaces.Dict(
                    {cam: gym.spaces.Box(0, 255, shape=(h, w, 3), dtype=np.uint8) for cam in CAMERA_NAMES}
                ),
            }
        )
        if config.oracle_state:
            shape = config.features["environment_state"].shape
            self.observation_space["environment_state"] = gym.spaces.Box(-np.inf, np.inf, shape=shape, dtype=np.float32)
        self._action_names = action_names(config.action_space)
        self.action_space = gym.spaces.Box(-np.inf, np.inf, shape=(len(self._action_names),), dtype=np.float32)
        arm, self._cameras = make_follower_backend("twin", config, twin_id=f"env-{id(self)}")
        assert isinstance(arm, TwinFollowerArm)
        self._arm = arm
        self._arm.connect()
        self.task_description = self._arm.twin.task.description
        self.task = self._arm.twin.task.description
        self._max_steps = config.max_episode_steps
        self._force_norms: list[float] = []
        self._steps = 0
        self._seed: int | None = None
        self._success = False

    def _observation(self) -> dict:
        state = self._arm.read_state()
        self._last_state = state
        self._force_norms.append(float(np.linalg.norm(state.tcp_wrench[:3])))
        pixels = {name: camera.read() for name, camera in self._cameras.items()}
        obs = {"agent_pos": state_vector(state), "pixels": pixels}
        self._last_observation = obs
        if self.config.oracle_state:
            twin = self._arm.twin
            obs["environment_state"] = twin.task.oracle_state(twin.model, twin.data)
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**31 - 1))
        self._seed = seed
        self._arm.reset_scene(seed)
        self._force_norms, self._steps, self._success = [], 0, False
        self._t0 = time.perf_counter()
        return self._observation(), {"is_success": False}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (len(self._action_names),):
            raise ValueError(f"wrench_act_sim takes a 7-D action {self._action_names}, got shape {action.shape}")
        gripper = float(np.clip(action[6], 0.0, 1.0))
        try:
            if self.config.action_space == "wrench":
                self._arm.command_wrench(action[:6], gripper)
            else:
                self._arm.command_pose(action[:6], gripper)
        except SafetyFaultError as exc:  # force mode stopped (the contact-force limit): the episode ends, failed
            self._steps += 1
            info = {"is_success": False, "safety_stop": str(exc), **self._episode_summary()}
            return self._last_observation, 0.0, True, False, info
        self._steps += 1
        obs = self._observation()
        self._success = self._success or self._arm.twin.is_success()
        if self.config.step_log:
            self._log_step(action)
        terminated = self._success
        truncated = not terminated and self._steps >= self._max_steps
        info = {"is_success": self._success}
        if terminated or truncated:
            info.update(self._episode_summary())
        return obs, float(self._success), terminated, truncated, info

    def _log_step(self, action: np.ndarray) -> None:
        twin, state = self._arm.twin, self._last_state  # the state the step's observation was built from
        record = {
            "seed": self._seed,
            "step": self._steps,
            "action": np.round(action, 4).tolist(),
            "tcp_pose": np.round(state.tcp_pose, 5).tolist(),
            "tcp_wrench": np.round(state.tcp_wrench, 3).tolist(),
            "goal": {name: _rounded(value) for name, value in twin.goal().items()},
            "outcome": twin.outcome(),
        }
        path = Path(self.config.step_log)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("a") as f:
            f.write(json.dumps(record) + "\n")

    def _episode_summary(self) -> dict:
        forces = np.asarray(self._force_norms)
        summary = {
            "task": self.config.task,
            "seed": self._seed,
            "success": bool(self._success),
            "steps": self._steps,
            "sim_time_s": round(self._steps / self.config.fps, 3),
            "wall_time_s": round(time.perf_counter() - self._t0, 3),
            "p99_force_n": float(force_percentile(forces, 99.0)),
            "max_force_n": float(forces.max()) if forces.size else 0.0,
            "outcome": self._arm.twin.outcome(),
        }
        if self.config.episode_log:
            path = Path(self.config.episode_log)
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("a") as f:
                f.write(json.dumps(summary) + "\n")
                f.flush()
                os.fsync(f.fileno())
        return summary

    def render(self) -> np.ndarray:
        return self._cameras[self.config.render_camera].read()

    def close(self) -> None:
        if self._arm.is_connected:
            self._arm.disconnect()


def make_wrench_act_sim_env(config: WrenchActSimEnvConfig) -> gym.Env:
    """The env with a TimeLimit, so lerobot-eval can read `_max_episode_steps`."""
    return gym.wrappers.TimeLimit(WrenchActSimEnv(config), max_episode_steps=config.max_episode_steps)

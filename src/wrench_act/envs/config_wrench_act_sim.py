"""Configuration of the `wrench_act_sim` env: the follower twin, stepped by a policy at 50 Hz."""

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig

from wrench_act.features import CAMERA_NAMES, ORACLE_STATE_FEATURE, STATE_NAMES, action_names
from wrench_act.follower_settings import FollowerSettings
from wrench_act.sim.tasks import TASKS

ENV_TYPE = "wrench_act_sim"


@EnvConfig.register_subclass(ENV_TYPE)
@dataclass
class WrenchActSimEnvConfig(FollowerSettings, EnvConfig):
    """Observations are exactly `ur5e_follower`'s dataset features; the action is its 7-D action: the wrench
    (`action_space="wrench"`, default) or a TCP pose executed by the impedance law (`action_space="pose"`).

    The follower's settings (`FollowerSettings`: force mode, safety, wrench law, impedance, twin physics) are the
    robot's, under the same names. Camera sizes must match the dataset the policy was trained on
    (`--env.camera_height/width`).

    The env is stepped once per 50 Hz control period and waits for the policy. How often the policy is queried
    is the policy's choice (its `select_action` owns the action queue): for `wrench_act`, `--policy.inference_hz`,
    `--policy.inference_latency_s`, `--policy.n_action_steps` and `--policy.temporal_ensemble_coeff`.
    """

    fps: int = 50
    # Camera whose image `render()` returns for lerobot-eval's videos.
    render_camera: str = "side"
    # Episode step limit; None uses the task's time limit (15 s for peg insertion, 750 steps at 50 Hz).
    episode_length: int | None = None
    # Append one JSON line per finished episode here (success, 99th-percentile contact force, ...); "" = off.
    episode_log: str = ""
    # Diagnostics: append one JSON line per step here (seed, step, action, TCP pose and measured wrench, the task's
    # goal positions and outcome measures; m, rad, N, Nm, base frame); "" = off.
    step_log: str = ""
    # Oracle perception, never a default: also observe `environment_state`, the task's object positions from the
    # simulator (LeRobot's `observation.environment_state`), for a policy trained on `--oracle_state` data.
    oracle_state: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"unknown wrench_act_sim task {self.task!r}; available: {sorted(TASKS)}")
        if self.render_camera not in CAMERA_NAMES:
            raise ValueError(f"render_camera must be one of {CAMERA_NAMES}, got {self.render_camera!r}")
        if abs(self.fps * self.twin_physics.control_period_s - 1.0) > 1e-9:
            raise ValueError(
                f"fps={self.fps} disagrees with twin_physics.control_period_s={self.twin_physics.control_period_s}"
            )
        self.features = {
            "action": PolicyFeature(type=FeatureType.ACTION, shape=(len(action_names(self.action_space)),)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(len(STATE_NAMES),)),
        }
        self.features_map = {"action": "action", "agent_pos": "observation.state"}
        if self.oracle_state:
            names = TASKS[self.task]().oracle_state_names()
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(len(names),))
            self.features_map["environment_state"] = ORACLE_STATE_FEATURE
        for cam in CAMERA_NAMES:
            key = f"pixels/{cam}"
            self.features[key] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.camera_height, self.camera_width, 3)
            )
            self.features_map[key] = f"observation.images.{cam}"

    @property
    def max_episode_steps(self) -> int:
        if self.episode_length is not None:
            return self.episode_length
        return round(TASKS[self.task]().time_limit_s * self.fps)

    @property
    def gym_kwargs(self) -> dict:
        return {"config": self}

    def create_envs(self, n_envs: int, use_async_envs: bool = False) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        from lerobot.envs.utils import freeze_after_episode_end

        from wrench_act.envs.wrench_act_sim import make_wrench_act_sim_env

        # LeRobot's rollout steps a batch until its slowest episode ends; a sub-env whose episode has ended is
        # frozen (LeRobot's wrapper) instead of auto-resetting into an unseeded episode nobody counts.
        fns = [freeze_after_episode_end(lambda: make_wrench_act_sim_env(self)) for _ in range(n_envs)]
        if use_async_envs and n_envs > 1:
            vec = gym.vector.AsyncVectorEnv(
                fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, context="forkserver"
            )
        else:
            vec = gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
        return {ENV_TYPE: {0: vec}}

"""The twin as a LeRobot env (`--env.type=wrench_act_sim`) for stock lerobot-eval."""

from wrench_act.envs.config_wrench_act_sim import WrenchActSimEnvConfig

__all__ = ["WrenchActSimEnvConfig"]

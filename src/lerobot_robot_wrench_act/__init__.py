"""Import shim: LeRobot's CLIs import installed distributions named `lerobot_robot_*`; this registers wrench_act."""

import wrench_act.plugin  # noqa: F401  (registers the robot, teleoperator, policy, env and camera types)

"""Import shim: LeRobot's CLIs import installed distributions named `lerobot_robot_*`; this registers wrench_act."""

import wrench_act  # noqa: F401  (registers the robot, teleoperator, policy and env types)

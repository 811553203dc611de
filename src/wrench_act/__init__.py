"""wrench_act: force-domain imitation learning on LeRobot. Importing a module registers nothing; the LeRobot types
are registered by `wrench_act.plugin`, which LeRobot's CLIs import through the `lerobot_robot_wrench_act` shim."""

__version__ = "0.1.0"

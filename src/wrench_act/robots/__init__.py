"""LeRobot robots provided by wrench_act."""

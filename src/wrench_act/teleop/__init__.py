"""LeRobot teleoperators provided by wrench_act."""

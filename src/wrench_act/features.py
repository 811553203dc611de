"""Dataset feature names shared by the robot, the teleoperator, the env and the generator (exact, in order)."""

POSE_NAMES = ("ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz")  # m, rad (rotation vector), base frame
TWIST_NAMES = ("ee_vel.x", "ee_vel.y", "ee_vel.z", "ee_vel.wx", "ee_vel.wy", "ee_vel.wz")  # m/s, rad/s
FT_NAMES = ("ft.fx", "ft.fy", "ft.fz", "ft.tx", "ft.ty", "ft.tz")  # N, Nm at the TCP, base frame
GRIPPER_NAME = "gripper.pos"  # 0 open .. 1 closed
STATE_NAMES = POSE_NAMES + TWIST_NAMES + FT_NAMES + (GRIPPER_NAME,)  # the 19 state values
WRENCH_NAMES = ("wrench.fx", "wrench.fy", "wrench.fz", "wrench.tx", "wrench.ty", "wrench.tz")  # N, Nm
WRENCH_ACTION_NAMES = WRENCH_NAMES + (GRIPPER_NAME,)  # the 7-D wrench action
CAMERA_NAMES = ("top", "side", "wrist")


def state_features() -> dict[str, type]:
    return dict.fromkeys(STATE_NAMES, float)


def camera_features(height: int, width: int) -> dict[str, tuple[int, int, int]]:
    return {name: (height, width, 3) for name in CAMERA_NAMES}


def wrench_action_features() -> dict[str, type]:
    return dict.fromkeys(WRENCH_ACTION_NAMES, float)

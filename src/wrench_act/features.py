"""Dataset feature names shared by the robot, the teleoperator, the env and the generator (exact, in order)."""

POSE_NAMES = ("ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz")  # m, rad (rotation vector), base frame
TWIST_NAMES = ("ee_vel.x", "ee_vel.y", "ee_vel.z", "ee_vel.wx", "ee_vel.wy", "ee_vel.wz")  # m/s, rad/s
FT_NAMES = ("ft.fx", "ft.fy", "ft.fz", "ft.tx", "ft.ty", "ft.tz")  # N, Nm at the TCP, base frame
GRIPPER_NAME = "gripper.pos"  # 0 open .. 1 closed
STATE_NAMES = POSE_NAMES + TWIST_NAMES + FT_NAMES + (GRIPPER_NAME,)  # the 19 state values
WRENCH_NAMES = ("wrench.fx", "wrench.fy", "wrench.fz", "wrench.tx", "wrench.ty", "wrench.tz")  # N, Nm
WRENCH_ACTION_NAMES = WRENCH_NAMES + (GRIPPER_NAME,)  # the 7-D wrench action
POSE_ACTION_NAMES = POSE_NAMES + (GRIPPER_NAME,)  # the 7-D pose action (VR-style baseline): m, rad, 0..1
ACTION_SPACES = ("wrench", "pose")
CAMERA_NAMES = ("top", "side", "wrist")
# Oracle perception (twin only, never a default input): the task's object positions (m, base frame) from the
# simulator, under LeRobot's environment-state key; names from `Task.oracle_state_names()`.
ORACLE_STATE_FEATURE = "observation.environment_state"
# The same object positions as labels (twin only), outside LeRobot's `observation.*` and `action*` namespaces, so
# that no LeRobot policy takes them as an input (`dataset_to_policy_features` skips such keys): they train the
# camera backbone to locate the task's objects (`wrench-act-generate --object_labels`).
OBJECT_LABELS_FEATURE = "twin.object_positions"


def state_features() -> dict[str, type]:
    return dict.fromkeys(STATE_NAMES, float)


def camera_features(height: int, width: int) -> dict[str, tuple[int, int, int]]:
    return {name: (height, width, 3) for name in CAMERA_NAMES}


def wrench_action_features() -> dict[str, type]:
    return dict.fromkeys(WRENCH_ACTION_NAMES, float)


def action_names(action_space: str) -> tuple[str, ...]:
    """The 7 action feature names of `action_space` ("wrench" or "pose")."""
    if action_space == "wrench":
        return WRENCH_ACTION_NAMES
    if action_space == "pose":
        return POSE_ACTION_NAMES
    raise ValueError(f"unknown action_space {action_space!r}; available: {list(ACTION_SPACES)}")


def action_space_of(names: list[str] | tuple[str, ...]) -> str:
    """The action space ("wrench" or "pose") whose 7 feature names are `names`; ValueError for any others."""
    for space in ACTION_SPACES:
        if tuple(names) == action_names(space):
            return space
    expected = f"{list(WRENCH_ACTION_NAMES)} nor {list(POSE_ACTION_NAMES)}"
    raise ValueError(f"action names {list(names)} are neither {expected}")


def action_features(action_space: str) -> dict[str, type]:
    return dict.fromkeys(action_names(action_space), float)


def oracle_state_feature(names: list[str]) -> dict:
    """The dataset feature of the oracle-perception state with these value names."""
    return {"dtype": "float32", "shape": (len(names),), "names": list(names)}

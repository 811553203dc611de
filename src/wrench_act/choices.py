"""The closed sets a config field can take, as `Literal` types: draccus then checks a value on the command line
and lists the choices in `--help` and in its error (`tests/test_choices.py` keeps them equal to the code's)."""

from typing import Literal, get_args

# Where an arm runs: the MuJoCo twin, or the real UR5e through the ur_rtde wheel (`backends.py`).
Backend = Literal["twin", "ur_rtde"]
# Where `ur5e_vr_pose` gets its poses: the twin's scripted person, or a real headset or phone over WebXR.
VRBackend = Literal["twin", "webxr"]
# What the policy commands: the TCP wrench, or a TCP pose for the impedance baseline (`features.py`).
ActionSpace = Literal["wrench", "pose"]
# The twin's tasks (`sim/tasks/__init__.py`).
TaskName = Literal[
    "peg_insertion", "connector_insertion", "fuse_clipping", "fan_insertion", "pen_writing", "pen_writing_raised"
]
# How the twin's simulated time advances (`sim/config_twin.py`).
TwinClock = Literal["lockstep", "wall"]


def check_backend(backend: str) -> None:
    """Refuse an arm backend that is not one of `Backend`'s (a config built in Python bypasses draccus's check)."""
    if backend not in get_args(Backend):
        raise ValueError(f"unknown arm backend {backend!r}; available: {list(get_args(Backend))}")

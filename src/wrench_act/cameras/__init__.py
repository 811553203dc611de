"""LeRobot camera types of wrench_act; importing this package registers them with `CameraConfig`.

`FakeURCamera` must be importable from here: LeRobot's `make_cameras_from_configs` looks a plugin camera up in the
parent package of its config's module (`lerobot.utils.import_utils.make_device_from_device_class`).
"""

from wrench_act.cameras.fake_ur_camera import (
    CameraSizeMismatchError,
    FakeURCamera,
    FakeURCameraConfig,
    FakeURCameraError,
    fake_ur_cameras,
)

__all__ = ["CameraSizeMismatchError", "FakeURCamera", "FakeURCameraConfig", "FakeURCameraError", "fake_ur_cameras"]

"""From a VR controller's pose to a TCP pose target in the robot base frame: calibration, clutch, scale, safety.

Frames:
- **XR**: WebXR's `local-floor` reference space, in which the headset's page reports the controller: x right,
  y up, z back (towards the operator), metres, gravity-aligned (y is up), origin where the session started.
- **Operator**: x forward, y left, z up: XR turned by `XR_TO_OPERATOR`.
- **Base**: the robot base frame, z up. Both are gravity-aligned, so calibration is one yaw angle, the heading of
  the robot's +x axis as the operator sees it; it is measured by moving the controller along the robot's +x.

Motion is relative: while the clutch is held the target moves by the controller's motion since the clutch
engaged, scaled, from where the target was then. Released, the target holds still, so the operator can re-grip.
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.safety import SafetyLimits
from wrench_act.spatial import matrix_to_rotvec, rotvec_to_matrix

# Columns: the XR axes (right, up, back) written in the operator frame (forward, left, up).
XR_TO_OPERATOR = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass
class VRPoseSettings:
    """How controller motion becomes a target (m, rad, s; base frame)."""

    # Target displacement per metre of controller displacement, times the page's own scale slider.
    motion_scale: float = 1.0
    # Target rotation angle per radian of controller rotation.
    rotation_scale: float = 1.0
    # The target never leaves this box (m, base frame); the follower's safety layer has its own, the same by default.
    workspace_min_m: tuple[float, float, float] = SafetyLimits.workspace_min_m
    workspace_max_m: tuple[float, float, float] = SafetyLimits.workspace_max_m
    # The target moves towards the operator's at most this fast (m/s, rad/s): a fast swing is followed smoothly.
    max_speed_m_s: float = 0.25
    max_angular_speed_rad_s: float = 1.0
    # Consecutive controller samples further apart than this are a tracking glitch: the clutch re-engages there.
    max_sample_jump_m: float = 0.05
    max_sample_jump_rad: float = 0.6
    # The rate limit's step never spans more than this (s): after a pause the target does not leap.
    max_step_s: float = 0.1
    # Calibration: the controller moves at least this far (m) horizontally along the robot's +x.
    calibration_min_travel_m: float = 0.10

    def __post_init__(self) -> None:
        for name in ("motion_scale", "rotation_scale", "max_speed_m_s", "max_angular_speed_rad_s", "max_step_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"VR pose setting {name} must be a positive number, got {value}")
        low, high = np.asarray(self.workspace_min_m, float), np.asarray(self.workspace_max_m, float)
        if low.shape != (3,) or high.shape != (3,) or not np.all(low < high):
            raise ValueError(f"VR workspace box needs min < max on x, y, z (m), got {low.tolist()} .. {high.tolist()}")


@dataclass
class ControllerSample:
    """One controller pose from the page, in the XR frame."""

    position_m: np.ndarray  # (3,)
    rotation: np.ndarray  # (3, 3), controller axes in the XR frame
    clutch: bool  # the "move" button is held
    gripper_closed: bool
    scale: float = 1.0  # the page's own scale slider
    received_s: float = 0.0  # time.monotonic() when it arrived


def quaternion_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion given as (x, y, z, w), normalised first."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def xr_to_base(yaw_rad: float) -> np.ndarray:
    """Rotation taking XR-frame vectors to the base frame, for a calibration yaw (rad)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ XR_TO_OPERATOR


def calibration_yaw(start_m: np.ndarray, end_m: np.ndarray, min_travel_m: float) -> float:
    """The yaw (rad) that makes a controller motion from `start_m` to `end_m` (XR frame) point along base +x.

    The motion must be mostly horizontal and at least `min_travel_m` long, else `ValueError` says what to redo.
    """
    d = XR_TO_OPERATOR @ (np.asarray(end_m, float) - np.asarray(start_m, float))
    horizontal = float(np.hypot(d[0], d[1]))
    if horizontal < min_travel_m:
        raise ValueError(
            f"the controller moved {horizontal * 100:.1f} cm horizontally; move it at least "
            f"{min_travel_m * 100:.0f} cm along the robot's +x axis"
        )
    if abs(d[2]) > horizontal:
        raise ValueError(f"the motion was mostly vertical ({d[2] * 100:+.1f} cm up); move along the robot's +x axis")
    return float(-np.arctan2(d[1], d[0]))


def _limit_rotation(current: np.ndarray, desired: np.ndarray, max_angle_rad: float) -> np.ndarray:
    """`desired`, or the rotation `max_angle_rad` from `current` towards it along the shortest path."""
    delta = matrix_to_rotvec(desired @ current.T)
    angle = float(np.linalg.norm(delta))
    if angle <= max_angle_rad:
        return desired
    return rotvec_to_matrix(delta * (max_angle_rad / angle)) @ current


@dataclass
class ClutchedPoseTarget:
    """The TCP pose target (base frame) that a clutched, scaled, clamped and rate-limited controller drives."""

    settings: VRPoseSettings
    yaw_rad: float
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        self._to_base = xr_to_base(self.yaw_rad)
        self._engaged = False
        self._ref: ControllerSample | None = None
        self._anchor_position = self.position_m.copy()
        self._anchor_rotation = self.rotation.copy()
        self._previous: ControllerSample | None = None
        self._last_update_s: float | None = None

    @property
    def engaged(self) -> bool:
        return self._engaged

    def pose(self) -> np.ndarray:
        """The target (6,): position (m) and rotation vector (rad), base frame."""
        return np.concatenate([self.position_m, matrix_to_rotvec(self.rotation)])

    def reset(self, tcp_pose: np.ndarray) -> None:
        """Hold at `tcp_pose` (6,: m, rotation vector rad), the clutch released: the arm stays where it is."""
        pose = np.asarray(tcp_pose, dtype=float)
        self.position_m = np.clip(pose[:3], self.settings.workspace_min_m, self.settings.workspace_max_m)
        self.rotation = rotvec_to_matrix(pose[3:])
        self._engaged, self._ref, self._previous, self._last_update_s = False, None, None, None

    def update(self, sample: ControllerSample, now_s: float) -> np.ndarray:
        """Advance the target with a controller sample at `now_s` (s, monotonic); the new target (6,)."""
        s = self.settings
        dt = 0.0 if self._last_update_s is None else min(max(now_s - self._last_update_s, 0.0), s.max_step_s)
        self._last_update_s = now_s
        if not sample.clutch:
            self._engaged, self._previous = False, None
            return self.pose()
        if not self._engaged or self._is_jump(sample):
            self._engaged, self._ref = True, sample
            self._anchor_position, self._anchor_rotation = self.position_m.copy(), self.rotation.copy()
        self._previous = sample
        ref = self._ref
        assert ref is not None
        moved = self._to_base @ (sample.position_m - ref.position_m) * (s.motion_scale * sample.scale)
        turned = self._to_base @ (sample.rotation @ ref.rotation.T) @ self._to_base.T
        turned = rotvec_to_matrix(matrix_to_rotvec(turned) * s.rotation_scale)
        desired_position = np.clip(self._anchor_position + moved, s.workspace_min_m, s.workspace_max_m)
        desired_rotation = turned @ self._anchor_rotation
        step = desired_position - self.position_m
        distance = float(np.linalg.norm(step))
        if distance > s.max_speed_m_s * dt:
            step *= s.max_speed_m_s * dt / distance
        self.position_m = self.position_m + step
        self.rotation = _limit_rotation(self.rotation, desired_rotation, s.max_angular_speed_rad_s * dt)
        return self.pose()

    def _is_jump(self, sample: ControllerSample) -> bool:
        prev = self._previous
        if prev is None:
            return False
        jump_m = float(np.linalg.norm(sample.position_m - prev.position_m))
        jump_rad = float(np.linalg.norm(matrix_to_rotvec(sample.rotation @ prev.rotation.T)))
        return jump_m > self.settings.max_sample_jump_m or jump_rad > self.settings.max_sample_jump_rad

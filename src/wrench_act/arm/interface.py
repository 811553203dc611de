"""What the robot and teleoperator classes need from an arm, and nothing more.

Frames and units: every pose, twist and wrench is in the robot base frame at the TCP.
Pose (x, y, z, rx, ry, rz): m and rotation vector (rad). Twist: m/s and rad/s. Wrench: N and Nm, the wrench
the tool applies to its environment (UR force-mode convention), so pressing down on a table reads fz < 0.
"""

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class ForceModeSettings:
    """UR force-mode parameters (URScript force_mode, force_mode_set_damping, force_mode_set_gain_scaling)."""

    # Max TCP speed on compliant axes: vx, vy, vz (m/s), wx, wy, wz (rad/s). Force mode never exceeds these.
    speed_limits: tuple[float, float, float, float, float, float] = (0.1, 0.1, 0.1, 0.5, 0.5, 0.5)
    # force_mode_set_damping in [0, 1]: 0 keeps its speed, 1 stops at once. ur_rtde's own script sets 0.025.
    damping: float = 0.025
    # force_mode_set_gain_scaling in [0, 2]; above 1 can be unstable against hard surfaces. ur_rtde sets 0.5.
    gain_scaling: float = 0.5

    def __post_init__(self) -> None:
        if len(self.speed_limits) != 6 or min(self.speed_limits) <= 0.0:
            raise ValueError(f"speed_limits needs 6 positive values (m/s, rad/s), got {self.speed_limits}")
        if not 0.0 <= self.damping <= 1.0:
            raise ValueError(f"force-mode damping must lie in [0, 1], got {self.damping}")
        if not 0.0 < self.gain_scaling <= 2.0:
            raise ValueError(f"force-mode gain scaling must lie in (0, 2], got {self.gain_scaling}")


@dataclass
class ArmState:
    """One synchronous reading of an arm, base frame at the TCP."""

    time_s: float
    tcp_pose: np.ndarray  # (6,) m, rad (rotation vector)
    tcp_twist: np.ndarray  # (6,) m/s, rad/s
    tcp_wrench: np.ndarray  # (6,) N, Nm; payload-compensated F/T, the wrench the tool applies to the environment
    gripper_pos: float  # 0 open .. 1 closed
    commanded_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))  # (6,) last wrench sent to force mode
    watchdog_tripped: bool = False


@dataclass(frozen=True)
class HandleCalibration:
    """A leader handle's identified load and its sensor's bias (sensor frame), with the fit's residual
    (`control/handle_gravity.py` fits and applies it)."""

    mass_kg: float
    com_in_sensor_m: tuple[float, float, float]
    force_bias_n: tuple[float, float, float]
    torque_bias_nm: tuple[float, float, float]
    # RMS of the fit's residual over the calibration poses (N, Nm): the model error and the sensor's noise.
    residual_force_n: float = 0.0
    residual_torque_nm: float = 0.0
    poses: int = 0

    def bias(self) -> np.ndarray:
        """(6,) the sensor's bias (N, Nm, sensor frame)."""
        return np.array([*self.force_bias_n, *self.torque_bias_nm], dtype=float)

    def with_bias(self, bias: np.ndarray) -> "HandleCalibration":
        """The same handle with a new sensor bias (6,) (N, Nm): the sensor drifts, the handle does not."""
        b = np.asarray(bias, dtype=float)
        return HandleCalibration(
            self.mass_kg,
            self.com_in_sensor_m,
            tuple(float(v) for v in b[:3]),
            tuple(float(v) for v in b[3:]),
            self.residual_force_n,
            self.residual_torque_nm,
            self.poses,
        )


@dataclass
class PayloadCheck:
    """What the follower's payload setting leaves unmodelled, measured at rest in a few tool orientations
    (`control/payload_check.py`): the tool's mass minus the configured one, and its first moment about the flange
    minus the configured one (flange frame), with the fit's residual."""

    configured_mass_kg: float
    configured_cog_m: tuple[float, float, float]  # flange frame
    mass_error_kg: float  # measured minus configured
    first_moment_error_kg_m: tuple[float, float, float]  # measured m c minus configured m c, flange frame
    residual_force_n: float = 0.0
    residual_torque_nm: float = 0.0
    poses: int = 0

    @property
    def measured_mass_kg(self) -> float:
        return self.configured_mass_kg + self.mass_error_kg

    @property
    def measured_cog_m(self) -> tuple[float, float, float]:
        """The tool's centre of gravity (m, flange frame) that the readings imply."""
        moment = self.configured_mass_kg * np.asarray(self.configured_cog_m) + np.asarray(self.first_moment_error_kg_m)
        return tuple(float(v) for v in moment / self.measured_mass_kg)


@runtime_checkable
class FollowerArm(Protocol):
    """A follower UR5e in force mode: it holds a wrench (or, for the pose baseline, a pose) target and runs the
    force-mode law on it every cycle."""

    @property
    def is_connected(self) -> bool: ...

    def connect(self) -> None:
        """Open the connection and enter force mode holding zero wrench."""

    def read_state(self) -> ArmState:
        """The latest state."""

    def command_wrench(self, wrench: np.ndarray, gripper_pos: float) -> np.ndarray:
        """Set the target wrench (6,) held until the next call; returns the target accepted.

        Raises `InvalidWrenchError` on malformed or non-finite input and then holds zero wrench.
        """

    def command_pose(self, tcp_pose: np.ndarray, gripper_pos: float) -> np.ndarray:
        """Pose action space: hold a TCP pose target (6,) executed by the Cartesian impedance law on force mode."""

    def clear_target(self) -> None:
        """Drop the held target: from the next cycle force mode holds zero wrench, damped to rest."""

    def stop(self) -> None:
        """Leave force mode and bring the arm to rest."""

    def disconnect(self) -> None:
        """`stop()` and close the connection."""


@runtime_checkable
class LeaderArm(Protocol):
    """A leader UR5e: a person pushes its F/T handle, and it is servoed to mirror the follower's pose."""

    # Whether the handle's weight loads its sensor, so that `identify_handle` must run before mirroring.
    requires_handle_calibration: bool

    @property
    def is_connected(self) -> bool: ...

    def connect(self) -> None:
        """Open the connection; nothing moves."""

    def identify_handle(self) -> HandleCalibration:
        """Tilt through a few orientations at rest and fit the handle's weight and the sensor's bias."""

    def start_mirroring(self, handle: HandleCalibration | None) -> None:
        """Move slowly to the follower's pose, tare there at rest with the handle's weight compensated, mirror."""

    def read_follower_state(self) -> ArmState:
        """The follower's state, read by the leader from the follower's controller (the pose to mirror)."""

    def servo_to_pose(self, tcp_pose: np.ndarray) -> None:
        """Track a TCP pose (6,) (the leader mirroring the follower)."""

    def read_state(self) -> ArmState:
        """The leader's state; its `tcp_wrench` is the operator's handle wrench as the follower's action."""

    def stop(self) -> None:
        """Stop servoing and bring the arm to rest."""

    def disconnect(self) -> None:
        """`stop()` and close the connection."""


@runtime_checkable
class ResettableScene(Protocol):
    """Optional follower capability: the backend sets up the next episode's scene itself. The twin has it; a real
    arm does not (a person resets its scene)."""

    def reset_scene(self, seed: int | None) -> None:
        """A new scene from `seed` (None: the next one), force mode re-entered at rest holding zero wrench."""


@runtime_checkable
class RezeroableForceSensor(Protocol):
    """Optional follower capability: the controller's F/T sensor drifts (with temperature) and is re-zeroed at rest
    between episodes. A real arm has it; the twin's sensor does not drift."""

    def rezero_force_sensor(self) -> None:
        """Zero the F/T sensor with the tool at rest and unloaded, force mode re-entered on zero wrench after it;
        refused (`ZeroingRefusedError`, the old zero kept, force mode on) while the tool moves or reads a load."""


@runtime_checkable
class PayloadCheckable(Protocol):
    """Optional follower capability: verify the configured payload before force mode starts. A real arm has it (its
    controller compensates the payload it is told); the twin's compensation is exact."""

    def connect_checking_payload(self) -> PayloadCheck:
        """`connect()`, but before force mode starts tilt the tool about its TCP through a few orientations at rest,
        fit what the payload setting leaves unmodelled, and return to the start; refused (`PayloadMismatchError`,
        disconnected) when the configured payload is off by more than the settings allow."""

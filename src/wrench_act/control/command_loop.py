"""Backend-agnostic 500 Hz wrench loop: hold the latest target, damp, and pass it through the safety layer.

A policy or teleoperator sets a target at its own rate (50 Hz); the force-mode loop of the backend (the twin's
inner loop or the ur_rtde driver thread) calls `tick` every cycle with the measured state and sends what it
returns. Every wrench that reaches force mode therefore went through `WrenchSafetyLayer.filter`.
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains, damped_wrench
from wrench_act.errors import InvalidWrenchError
from wrench_act.features import ACTION_SPACES
from wrench_act.safety import SafetyLimits, SafetyReport, WrenchSafetyLayer, check_wrench
from wrench_act.spatial import rotation_error, rotvec_to_matrix


@dataclass
class WrenchCommandLoop:
    """Holds the target wrench between policy steps and turns it into a safe force-mode command each cycle."""

    limits: SafetyLimits = field(default_factory=SafetyLimits)
    gains: WrenchLawGains = field(default_factory=WrenchLawGains)

    def __post_init__(self) -> None:
        self._layer = WrenchSafetyLayer(self.limits)
        self._over_since_s: float | None = None
        self._kd = self.gains.as_vector()
        self._target = np.zeros(6)
        self._target_clipped = False
        self._target_time_s = -np.inf
        self.last_report = SafetyReport()
        self.last_command = np.zeros(6)

    def set_target(self, wrench: np.ndarray, now_s: float) -> np.ndarray:
        """Accept a new target wrench (6,) at time `now_s` (s); returns it within the magnitude limits.

        Malformed or non-finite input raises `InvalidWrenchError` and zeroes the target.
        """
        try:
            target = check_wrench(wrench)
        except Exception:
            self.clear()
            raise
        self._target, self._target_clipped = self._layer.limit_magnitude(target)
        self._target_time_s = now_s
        return self._target.copy()

    @property
    def target(self) -> np.ndarray:
        """The held target wrench (6,) (N, Nm), within the magnitude limits."""
        return self._target.copy()

    def clear(self) -> None:
        """Drop the held target: the next ticks command zero wrench plus damping."""
        self._target = np.zeros(6)
        self._target_clipped = False
        self._target_time_s = -np.inf

    def check_contact(self, measured_wrench: np.ndarray, now_s: float) -> None:
        """Each cycle, with the measured F/T wrench (6,) (N, Nm): raises `ContactForceLimitError` when the contact
        force has stayed over its limit; the caller then stops force mode."""
        self._over_since_s = self._layer.check_contact(measured_wrench, self._over_since_s, now_s)

    def tick(
        self, now_s: float, tcp_position_m: np.ndarray, tcp_rotation: np.ndarray, tcp_twist: np.ndarray
    ) -> np.ndarray:
        """The wrench (6,) to send to force mode this cycle, base frame at the TCP."""
        stale = self._layer.is_stale(now_s - self._target_time_s)
        held = np.zeros(6) if stale else self._target
        wrench = damped_wrench(held, tcp_twist, self._kd)
        safe, report = self._layer.filter(wrench, tcp_position_m, tcp_twist, tcp_rotation)
        report.watchdog_tripped = stale
        report.clipped = report.clipped or (self._target_clipped and not stale)
        self.last_report, self.last_command = report, safe
        return safe


@dataclass
class PoseCommandLoop:
    """Pose actions on top of force mode: each cycle w = Kp (x_des - x) + Kd (xdot_des - xdot), then the same
    safety layer. xdot_des is the rate of change of successive targets. A stale target leaves only -Kd xdot."""

    limits: SafetyLimits = field(default_factory=SafetyLimits)
    gains: ImpedanceGains = field(default_factory=ImpedanceGains)

    def __post_init__(self) -> None:
        self._layer = WrenchSafetyLayer(self.limits)
        self._over_since_s: float | None = None
        self._kp, self._kd = self.gains.kp, self.gains.kd
        self.clear()
        self.last_report = SafetyReport()
        self.last_command = np.zeros(6)

    def clear(self) -> None:
        self._pos_des: np.ndarray | None = None
        self._rot_des: np.ndarray | None = None
        self._twist_des = np.zeros(6)
        self._target_time_s = -np.inf

    def set_target(self, pose: np.ndarray, now_s: float) -> np.ndarray:
        """Accept a TCP pose target (6,) (m, rotation vector rad, base frame); returns it."""
        arr = np.asarray(pose, dtype=float)
        if arr.shape != (6,) or not np.all(np.isfinite(arr)):
            self.clear()
            raise InvalidWrenchError(
                f"a pose target has 6 finite values (m, rad), got {arr.tolist()}; holding zero wrench"
            )
        rot = rotvec_to_matrix(arr[3:])
        dt = now_s - self._target_time_s
        if self._pos_des is not None and 0.0 < dt <= self.limits.watchdog_timeout_s:
            self._twist_des = np.concatenate([(arr[:3] - self._pos_des) / dt, rotation_error(rot, self._rot_des) / dt])
        else:
            self._twist_des = np.zeros(6)
        self._pos_des, self._rot_des, self._target_time_s = arr[:3].copy(), rot, now_s
        return arr.copy()

    def check_contact(self, measured_wrench: np.ndarray, now_s: float) -> None:
        """As `WrenchCommandLoop.check_contact`."""
        self._over_since_s = self._layer.check_contact(measured_wrench, self._over_since_s, now_s)

    def tick(
        self, now_s: float, tcp_position_m: np.ndarray, tcp_rotation: np.ndarray, tcp_twist: np.ndarray
    ) -> np.ndarray:
        stale = self._pos_des is None or self._layer.is_stale(now_s - self._target_time_s)
        if stale:
            wrench = -self._kd * tcp_twist
        else:
            error = np.concatenate([self._pos_des - tcp_position_m, rotation_error(self._rot_des, tcp_rotation)])
            wrench = self._kp * error + self._kd * (self._twist_des - tcp_twist)
        safe, report = self._layer.filter(wrench, tcp_position_m, tcp_twist, tcp_rotation)
        report.watchdog_tripped = stale and self._pos_des is not None
        self.last_report, self.last_command = report, safe
        return safe


CommandLoop = WrenchCommandLoop | PoseCommandLoop


def make_command_loop(
    action_space: str, limits: SafetyLimits, gains: WrenchLawGains, impedance: ImpedanceGains | None = None
) -> CommandLoop:
    """The loop for an action space, the same on every backend: `wrench` (damped wrench targets) or `pose`
    (the impedance law, `impedance` or its defaults)."""
    if action_space == "wrench":
        return WrenchCommandLoop(limits, gains)
    if action_space == "pose":
        return PoseCommandLoop(limits, impedance or ImpedanceGains())
    raise ValueError(f"unknown action_space {action_space!r}; available: {list(ACTION_SPACES)}")

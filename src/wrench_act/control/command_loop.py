"""Backend-agnostic 500 Hz wrench loop: hold the latest target, damp, and pass it through the safety layer.

A policy or teleoperator sets a target at its own rate (50 Hz); the force-mode loop of the backend (the twin's
inner loop or the ur_rtde driver thread) calls `tick` every cycle with the measured state and sends what it
returns. Every wrench that reaches force mode therefore went through `WrenchSafetyLayer.filter`.
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.control.wrench_law import WrenchLawGains, damped_wrench
from wrench_act.safety import SafetyLimits, SafetyReport, WrenchSafetyLayer, check_wrench


@dataclass
class WrenchCommandLoop:
    """Holds the target wrench between policy steps and turns it into a safe force-mode command each cycle."""

    limits: SafetyLimits = field(default_factory=SafetyLimits)
    gains: WrenchLawGains = field(default_factory=WrenchLawGains)

    def __post_init__(self) -> None:
        self._layer = WrenchSafetyLayer(self.limits)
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

    def clear(self) -> None:
        """Drop the held target: the next ticks command zero wrench plus damping."""
        self._target = np.zeros(6)
        self._target_clipped = False
        self._target_time_s = -np.inf

    def tick(self, now_s: float, tcp_position_m: np.ndarray, tcp_twist: np.ndarray) -> np.ndarray:
        """The wrench (6,) to send to force mode this cycle, base frame at the TCP."""
        stale = self._layer.is_stale(now_s - self._target_time_s)
        held = np.zeros(6) if stale else self._target
        wrench = damped_wrench(held, tcp_twist, self._kd)
        safe, report = self._layer.filter(wrench, tcp_position_m, tcp_twist)
        report.watchdog_tripped = stale
        report.clipped = report.clipped or (self._target_clipped and not stale)
        self.last_report, self.last_command = report, safe
        return safe

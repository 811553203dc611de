"""The one safety layer every commanded wrench passes through, on the twin and on the real arm.

All vectors are in the robot base frame at the TCP: force (N), torque (Nm), position (m), twist (m/s, rad/s).
The layer runs inside the 500 Hz force-mode loop, on the wrench about to be sent to force mode:

1. `check_wrench` rejects malformed or non-finite input with `InvalidWrenchError` (the caller then holds zero).
2. `is_stale` is the watchdog: a target older than the timeout is replaced by zero wrench, and the damping of
   the wrench law and of force mode bring the arm to rest.
3. `check_contact` stops force mode (`ContactForceLimitError`) when the measured contact force stays above its
   limit.
4. `filter` applies, in order: per-axis limits, norm limits, the workspace box (outward push removed, a virtual
   wall pushes back), the tilt cone (the tool axis within `max_tilt_rad` of its task orientation: torque that
   tilts it further removed, a virtual wall turns it back) and the TCP speed limit (no push along the velocity
   beyond the limit).
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.errors import InvalidWrenchError, SafetyFaultError
from wrench_act.spatial import cross3


@dataclass
class SafetyLimits:
    """Limits enforced on every commanded wrench. Defaults suit peg-in-hole work with a 1 kg gripper."""

    # Per-axis magnitude limits (N, Nm): the wrench is clipped axis by axis.
    max_force_n: tuple[float, float, float] = (30.0, 30.0, 40.0)
    max_torque_nm: tuple[float, float, float] = (3.0, 3.0, 3.0)
    # Norm limits (N, Nm): after clipping, force and torque are scaled down to these norms.
    max_force_norm_n: float = 45.0
    max_torque_norm_nm: float = 4.0
    # Measured TCP speed beyond which no wrench may push further along the velocity (m/s, rad/s).
    max_tcp_speed_m_s: float = 0.25
    max_tcp_angular_speed_rad_s: float = 1.0
    # Workspace box for the TCP position in the base frame (m).
    workspace_min_m: tuple[float, float, float] = (0.20, -0.35, 0.0)
    workspace_max_m: tuple[float, float, float] = (0.75, 0.35, 0.55)
    # Stiffness of the virtual wall that pushes the TCP back into the box (N/m).
    workspace_wall_stiffness_n_m: float = 400.0
    # The tool axis (the TCP's z axis, base frame) stays within max_tilt_rad of tilt_reference_axis, the tool axis
    # every task starts at (pointing down); beyond, a virtual wall of this stiffness turns it back (Nm/rad).
    tilt_reference_axis: tuple[float, float, float] = (0.0, 0.0, -1.0)
    max_tilt_rad: float = 1.0
    tilt_wall_stiffness_nm_rad: float = 10.0
    # The measured contact force (F/T force norm, N) above which force mode stops with a fault, once it has stayed
    # above for contact_force_hold_s (s): a contact spike of a few cycles does not stop it. The default is the UR
    # e-Series' default safety force limit; set it below the task's tolerance (a part, a fixture) on the pendant too.
    max_contact_force_n: float = 150.0
    contact_force_hold_s: float = 0.01
    # A target wrench older than this is stale: the layer commands zero wrench (s). 5 periods at 50 Hz.
    watchdog_timeout_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_force_n", "max_torque_nm"):
            values = getattr(self, name)
            if len(values) != 3 or min(values) <= 0.0:
                raise ValueError(f"SafetyLimits.{name} needs 3 positive values, got {values}")
        lo, hi = np.asarray(self.workspace_min_m), np.asarray(self.workspace_max_m)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(lo >= hi):
            raise ValueError(
                f"workspace_min_m {self.workspace_min_m} must be below workspace_max_m {self.workspace_max_m}"
            )
        if self.max_contact_force_n <= 0.0 or self.contact_force_hold_s < 0.0:
            raise ValueError("max_contact_force_n must be positive and contact_force_hold_s non-negative")
        if self.watchdog_timeout_s <= 0.0:
            raise ValueError(f"watchdog_timeout_s must be positive, got {self.watchdog_timeout_s}")
        if not 0.0 < self.max_tilt_rad < np.pi or np.linalg.norm(self.tilt_reference_axis) < 0.5:
            raise ValueError(
                f"max_tilt_rad must lie in (0, pi) and tilt_reference_axis be a direction, got {self.max_tilt_rad}, "
                f"{self.tilt_reference_axis}"
            )


class ContactForceLimitError(SafetyFaultError):
    """The measured contact force stayed above `max_contact_force_n`: force mode is stopped."""


@dataclass
class SafetyReport:
    """What the layer did to the last wrench; logged by the robot and recorded where useful."""

    watchdog_tripped: bool = False
    clipped: bool = False
    outside_workspace: bool = False
    over_tilt: bool = False
    over_speed: bool = False


def check_wrench(wrench: np.ndarray) -> np.ndarray:
    """Return `wrench` as a (6,) float array, or raise `InvalidWrenchError` naming the bad values."""
    arr = np.asarray(wrench, dtype=float)
    if arr.shape != (6,):
        raise InvalidWrenchError(f"a wrench has 6 values (fx, fy, fz in N; tx, ty, tz in Nm), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = [name for name, v in zip(("fx", "fy", "fz", "tx", "ty", "tz"), arr, strict=True) if not np.isfinite(v)]
        raise InvalidWrenchError(f"non-finite wrench components {bad}: {arr.tolist()}; holding zero wrench")
    return arr


@dataclass
class WrenchSafetyLayer:
    """Stateless filter from a requested wrench to a safe one, given the measured TCP state."""

    limits: SafetyLimits = field(default_factory=SafetyLimits)

    def __post_init__(self) -> None:
        lim = self.limits
        self._bound = np.concatenate([lim.max_force_n, lim.max_torque_nm])
        self._lo = np.asarray(lim.workspace_min_m, dtype=float)
        self._hi = np.asarray(lim.workspace_max_m, dtype=float)
        axis = np.asarray(lim.tilt_reference_axis, dtype=float)
        self._tilt_axis = axis / np.linalg.norm(axis)
        self._cos_max_tilt = float(np.cos(lim.max_tilt_rad))

    def check_contact(self, measured_wrench: np.ndarray, over_since_s: float | None, now_s: float) -> float | None:
        """The time since which the measured force (6,) (N, Nm) has been over the limit (None: it is not), given
        the previous one; raises `ContactForceLimitError` once it has been over for `contact_force_hold_s`. Its
        message says what was measured; the arm that stops adds what became of the motion."""
        lim = self.limits
        force = np.asarray(measured_wrench[:3], dtype=float)
        norm = float(np.sqrt(force @ force))
        if norm <= lim.max_contact_force_n:
            return None
        since = now_s if over_since_s is None else over_since_s
        if now_s - since >= lim.contact_force_hold_s:
            raise ContactForceLimitError(
                f"measured contact force {norm:.0f} N stayed above {lim.max_contact_force_n:.0f} N for "
                f"{(now_s - since) * 1e3:.0f} ms"
            )
        return since

    def is_stale(self, command_age_s: float) -> bool:
        """Watchdog: a target older than `watchdog_timeout_s` must be replaced by zero wrench."""
        return command_age_s > self.limits.watchdog_timeout_s

    def limit_magnitude(self, wrench: np.ndarray) -> tuple[np.ndarray, bool]:
        """Per-axis clip, then norm scaling of force and torque; returns the limited wrench and whether it changed."""
        lim = self.limits
        out = np.array(wrench, dtype=float)
        changed = False
        if (np.abs(out) > self._bound).any():
            out = np.minimum(np.maximum(out, -self._bound), self._bound)
            changed = True
        for sl, max_norm in ((slice(0, 3), lim.max_force_norm_n), (slice(3, 6), lim.max_torque_norm_nm)):
            norm = float(np.sqrt(out[sl] @ out[sl]))
            if norm > max_norm:
                out[sl] *= max_norm / norm
                changed = True
        return out, changed

    def filter(
        self,
        wrench: np.ndarray,
        tcp_position_m: np.ndarray,
        tcp_twist: np.ndarray,
        tcp_rotation: np.ndarray | None = None,
    ) -> tuple[np.ndarray, SafetyReport]:
        """Safe version of `wrench` (6,), base frame at the TCP, and a report of what was changed. The tilt cone
        applies when the TCP rotation (3, 3) (TCP frame -> base frame) is given."""
        lim = self.limits
        report = SafetyReport()
        out = np.array(wrench, dtype=float)

        if (np.abs(out) > self._bound).any():
            out = np.minimum(np.maximum(out, -self._bound), self._bound)
            report.clipped = True
        for sl, max_norm in ((slice(0, 3), lim.max_force_norm_n), (slice(3, 6), lim.max_torque_norm_nm)):
            norm = float(np.sqrt(out[sl] @ out[sl]))
            if norm > max_norm:
                out[sl] *= max_norm / norm
                report.clipped = True

        lo, hi = self._lo, self._hi
        below, above = tcp_position_m < lo, tcp_position_m > hi
        if below.any() or above.any():
            report.outside_workspace = True
            out[:3][below] = (
                np.maximum(out[:3][below], 0.0) + lim.workspace_wall_stiffness_n_m * (lo - tcp_position_m)[below]
            )
            out[:3][above] = (
                np.minimum(out[:3][above], 0.0) - lim.workspace_wall_stiffness_n_m * (tcp_position_m - hi)[above]
            )

        if tcp_rotation is not None:
            tool_axis = tcp_rotation[:, 2]
            cos_tilt = float(np.dot(tool_axis, self._tilt_axis))
            if cos_tilt < self._cos_max_tilt:
                # Turning about n = reference x tool axis tilts the tool axis further from the reference.
                n = cross3(self._tilt_axis, tool_axis)
                n_norm = float(np.sqrt(n @ n))
                if n_norm > 1e-9:
                    report.over_tilt = True
                    n /= n_norm
                    excess_rad = float(np.arccos(np.clip(cos_tilt, -1.0, 1.0))) - lim.max_tilt_rad
                    tilting = float(np.dot(out[3:], n))
                    out[3:] -= (max(tilting, 0.0) + lim.tilt_wall_stiffness_nm_rad * excess_rad) * n

        for sl, max_speed in ((slice(0, 3), lim.max_tcp_speed_m_s), (slice(3, 6), lim.max_tcp_angular_speed_rad_s)):
            velocity = tcp_twist[sl]
            speed = float(np.sqrt(velocity @ velocity))
            if speed > max_speed:
                report.over_speed = True
                direction = velocity / speed
                push = float(np.dot(out[sl], direction))
                if push > 0.0:
                    out[sl] -= push * direction
        return out, report

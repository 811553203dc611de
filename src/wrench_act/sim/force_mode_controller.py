"""The twin's model of the UR5e built-in force mode: an admittance controller closed on the F/T reading.

Each 2 ms cycle the controller turns the wrench error e = w_target - w_measured (base frame at the TCP; the wrench
the tool applies to the environment) into a reference TCP twist,

    v <- (1 - damping) * (v + gain_scaling * dt * M^-1 e),    |v_i| <= speed_limit_i,

and the joint position servos track the reference that v integrates (q_ref += J^+ v dt). In free space the TCP
therefore accelerates along the commanded wrench up to the speed limit; against a surface it settles where the
measured wrench equals the target. `damping` and `gain_scaling` mean what force_mode_set_damping and
force_mode_set_gain_scaling mean on the robot (damping = fraction of the reference speed removed per cycle).
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.arm.interface import ForceModeSettings


@dataclass
class AdmittanceParams:
    """Virtual inertia of the force-mode admittance (an internal UR parameter, chosen here for the twin)."""

    mass_kg: float = 2.0
    inertia_kg_m2: float = 0.05
    # First-order low-pass on the F/T reading the admittance closes on (Hz); the robot filters its sensor too.
    ft_cutoff_hz: float = 60.0
    # Damped-least-squares regularisation of the Jacobian inverse (m, rad).
    dls_lambda: float = 0.01
    # The inverse is recomputed once any joint moved this far since the last one (rad): between recomputations
    # the Jacobian changes by well under 0.1 %.
    jacobian_refresh_rad: float = 1e-3


@dataclass
class ForceModeController:
    """State of the emulated force mode: the reference twist and the filtered F/T reading."""

    settings: ForceModeSettings = field(default_factory=ForceModeSettings)
    params: AdmittanceParams = field(default_factory=AdmittanceParams)
    dt_s: float = 0.002

    def __post_init__(self) -> None:
        p = self.params
        self._inv_mass = 1.0 / np.array([p.mass_kg] * 3 + [p.inertia_kg_m2] * 3)
        self._speed_limits = np.asarray(self.settings.speed_limits, dtype=float)
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * p.ft_cutoff_hz * self.dt_s)
        self.reset()

    def reset(self) -> None:
        """Leave force mode: zero reference twist, forget the filtered reading; task frame = base, all compliant."""
        self.reference_twist = np.zeros(6)
        self._ft_filtered: np.ndarray | None = None
        self.task_rotation = np.eye(3)
        self.compliant = np.ones(6, dtype=bool)

    def set_task(self, task_rotation: np.ndarray, compliant: np.ndarray, speed_limits: np.ndarray) -> None:
        """force_mode's frame and selection: the admittance runs in the task frame (rotation (3, 3) in the base
        frame), non-compliant axes hold still, compliant ones move no faster than `speed_limits` (m/s, rad/s)."""
        rotation = np.asarray(task_rotation, dtype=float)
        if not np.allclose(rotation, self.task_rotation):
            # Keep the current motion across a frame change: re-express the reference twist in the new frame.
            base_twist = self._to_base(self.reference_twist)
            self.task_rotation = rotation
            self.reference_twist = self._to_task(base_twist)
        self.compliant = np.asarray(compliant, dtype=bool)
        self._speed_limits = np.asarray(speed_limits, dtype=float)

    def _to_task(self, v: np.ndarray) -> np.ndarray:
        r = self.task_rotation
        return np.concatenate([r.T @ v[:3], r.T @ v[3:]])

    def _to_base(self, v: np.ndarray) -> np.ndarray:
        r = self.task_rotation
        return np.concatenate([r @ v[:3], r @ v[3:]])

    def update(self, target_wrench: np.ndarray, measured_wrench: np.ndarray) -> np.ndarray:
        """One cycle: returns the new reference TCP twist (6,) in m/s and rad/s, base frame. `target_wrench` is in
        the task frame, `measured_wrench` in the base frame (both at the TCP)."""
        if self._ft_filtered is None:
            self._ft_filtered = measured_wrench.copy()
        else:
            self._ft_filtered += self._alpha * (measured_wrench - self._ft_filtered)
        error = target_wrench - self._to_task(self._ft_filtered)
        v = self.reference_twist + self.settings.gain_scaling * self.dt_s * self._inv_mass * error
        v *= 1.0 - self.settings.damping
        v = np.minimum(np.maximum(v, -self._speed_limits), self._speed_limits)
        v[~self.compliant] = 0.0
        self.reference_twist = v
        return self._to_base(v)

    def joint_velocity(self, jacobian: np.ndarray, reference_twist: np.ndarray) -> np.ndarray:
        """Joint velocities (rad/s) realising a TCP twist: damped least squares on the 6 x 6 TCP Jacobian."""
        jjt = jacobian @ jacobian.T
        jjt.flat[::7] += self.params.dls_lambda**2
        return jacobian.T @ np.linalg.solve(jjt, reference_twist)

    def dls_inverse(self, jacobian: np.ndarray) -> np.ndarray:
        """The damped-least-squares inverse J^T (J J^T + lambda^2 I)^-1 (6 x 6)."""
        jjt = jacobian @ jacobian.T
        jjt.flat[::7] += self.params.dls_lambda**2
        return jacobian.T @ np.linalg.inv(jjt)

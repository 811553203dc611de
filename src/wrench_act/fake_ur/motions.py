"""The fake controller's motions: force mode, movel, servoL, speedL, stopl and teach mode on the twin.

One `ArmMotion` holds the active motion and steps the twin by one controller cycle with it. Poses and twists are
in the base frame at the TCP (m, rad, m/s, rad/s); force mode's wrench is what the robot applies to its
environment. Program, safety and register state live in `controller.py`.
"""

from dataclasses import dataclass
from typing import Literal

import numpy as np

from wrench_act.drivers.ur.constants import SERVO_GAIN_RANGE, SERVO_LOOKAHEAD_RANGE_S
from wrench_act.fake_ur.control_script import ForceModeCommand
from wrench_act.sim.twin import Ur5eTwin
from wrench_act.spatial import clip_norm, rotation_error, rotvec_to_matrix

MotionMode = Literal["idle", "force", "movel", "servo", "speed", "stopping", "teach"]


@dataclass
class MotionSettings:
    """How the fake's position motions track their targets."""

    # movel / servoL / speedL tracking: feedback gain on the pose error (1/s).
    tracking_gain_per_s: float = 40.0
    # A movel is done once within these of its target (m, rad).
    arrive_tolerance_m: float = 5e-4
    arrive_tolerance_rad: float = 5e-3
    # A movel's time beyond its straight-line duration before it is declared done (s).
    movel_margin_s: float = 1.0
    # The controller turns at this many rad/s per m/s of a movel's speed (UR's movel).
    movel_rad_per_m: float = 4.0
    # servoL's speed limit (m/s, rad/s): it tracks its targets as fast as the arm allows.
    servo_speed: tuple[float, float] = (3.14, 3.14)
    # The ranges a UR controller accepts for servoL's lookahead time (s) and gain; outside them its servoj raises
    # a runtime error and the program stops.
    servo_lookahead_range_s: tuple[float, float] = SERVO_LOOKAHEAD_RANGE_S
    servo_gain_range: tuple[float, float] = SERVO_GAIN_RANGE
    # stopl's deceleration when none is given (m/s^2), and speedl's acceleration (m/s^2).
    default_deceleration_m_s2: float = 10.0
    default_acceleration_m_s2: float = 0.25


class ArmMotion:
    """The active motion of one fake UR5e and its state; `step` advances the twin by one cycle with it."""

    def __init__(self, twin: Ur5eTwin, settings: MotionSettings, log_event) -> None:
        self.twin = twin
        self.settings = settings
        self._log_event = log_event
        self.mode: MotionMode = "idle"
        self.force: ForceModeCommand | None = None
        self.twist = np.zeros(6)  # the commanded TCP twist of a position motion
        self.goal: np.ndarray | None = None  # movel / servoL target pose (6,)
        self._goal_speed = (0.25, 1.0)  # m/s, rad/s
        self._servo_gain, self._servo_lookahead_s = 0.0, 0.0  # set by each servo_l (1/s^2, s)
        self._movel_deadline_s = 0.0  # controller time by which the current movel is done (s)
        self._speed_target = np.zeros(6)
        self._speed_acc = settings.default_acceleration_m_s2
        self._speed_until_s = np.inf
        self._stop_decel = settings.default_deceleration_m_s2

    @property
    def done(self) -> bool:
        """Whether a blocking motion command has finished (force mode, servo and speed return at once)."""
        return self.mode in ("idle", "force", "teach", "servo", "speed")

    # ---------------------------------------------------------------------------------------------- commands
    def start_force_mode(self, command: ForceModeCommand) -> None:
        rotation = rotvec_to_matrix(command.task_frame[3:])
        compliant = command.selection != 0
        fm = self.twin.force_mode
        if self.mode != "force":
            fm.reset()
            self.mode = "force"
        fm.set_task(rotation, compliant, np.where(compliant, np.abs(command.limits), 0.0))
        self.force = command

    def end_force_mode(self) -> None:
        """Leave force mode, carrying its last reference twist into the next motion."""
        if self.mode == "force":
            self.twist = self.twin.force_mode._to_base(self.twin.force_mode.reference_twist)
            self.mode = "idle"
        self.force = None
        self.twin.force_mode.reset()

    def end(self) -> None:
        """Every motion ends: the arm decelerates to rest (a program stop, a protective stop)."""
        self.end_force_mode()
        self.mode = "stopping"
        self._stop_decel = self.settings.default_deceleration_m_s2

    def move_l(self, pose: np.ndarray, speed_m_s: float, now_s: float) -> None:
        self.end_force_mode()
        speed = max(speed_m_s, 1e-4)
        self.goal, self._goal_speed = np.asarray(pose, dtype=float), (speed, speed * self.settings.movel_rad_per_m)
        self.mode = "movel"
        # A movel ends when its trajectory ends: at the target, or at the latest after the longer of its
        # translation's and its rotation's durations plus a margin, so that a blocking moveL never hangs its client.
        pos, rot = self.twin.tcp_pose_matrix()
        distance_m = float(np.linalg.norm(self.goal[:3] - pos))
        angle_rad = float(np.linalg.norm(rotation_error(rotvec_to_matrix(self.goal[3:]), rot)))
        duration_s = max(distance_m / self._goal_speed[0], angle_rad / self._goal_speed[1])
        self._movel_deadline_s = now_s + duration_s + self.settings.movel_margin_s

    def servo_l(self, pose: np.ndarray, lookahead_s: float, gain: float) -> None:
        """Servo towards `pose` (6,) from the present twist: the TCP accelerates at `gain` (1/s^2) times the target
        minus where the TCP will be in `lookahead_s` at its present twist. A spring of damping ratio
        lookahead * sqrt(gain) / 2 (0.87 at gain 300 and 0.1 s) that trails a target moving at constant speed by
        `lookahead_s`; a high gain with a short lookahead rings, as UR's manual warns."""
        if self.mode == "force":
            self.end_force_mode()
        self.goal = np.asarray(pose, dtype=float)
        self._goal_speed = self.settings.servo_speed
        self._servo_gain, self._servo_lookahead_s = float(gain), float(lookahead_s)
        self.mode = "servo"

    def speed_l(self, twist: np.ndarray, acceleration_m_s2: float, duration_s: float, now_s: float) -> None:
        if self.mode == "force":
            self.end_force_mode()
        self._speed_target = np.asarray(twist, dtype=float)
        self._speed_acc = acceleration_m_s2 if acceleration_m_s2 > 0 else self.settings.default_acceleration_m_s2
        self._speed_until_s = now_s + duration_s if duration_s > 0 else np.inf
        self.mode = "speed"

    def stop_l(self, deceleration_m_s2: float) -> None:
        self._stop_decel = deceleration_m_s2 if deceleration_m_s2 > 0 else self.settings.default_deceleration_m_s2
        self.mode = "stopping"

    def teach_mode(self, enabled: bool) -> None:
        if enabled:
            self.end_force_mode()
            self.mode = "teach"
        elif self.mode == "teach":
            self.end()

    def scene_reset(self) -> None:
        """The twin's scene was reset with the arm at rest at home: force mode holds on, other motions end."""
        self.twist = np.zeros(6)
        if self.mode != "force":
            self.mode = "idle"

    def halt(self) -> None:
        self.mode, self.twist = "idle", np.zeros(6)

    # ------------------------------------------------------------------------------------------------ stepping
    def step(self, now_s: float, dt_s: float) -> None:
        """Advance the twin by one cycle of `dt_s` with the active motion; `now_s` is the controller's time."""
        twin = self.twin
        if self.mode == "force" and self.force is not None:
            wrench = self.force.wrench
            twin.step(lambda *_: wrench)
            return
        if self.mode == "teach":
            zero = np.zeros(6)
            twin.step(lambda *_: zero)
            return
        if self.mode == "servo" and self.goal is not None:
            self._servo(dt_s)
        elif self.mode == "movel" and self.goal is not None:
            self._track_goal(now_s)
        elif self.mode == "speed":
            target = self._speed_target if now_s < self._speed_until_s else np.zeros(6)
            self.twist = self.twist + clip_norm(target - self.twist, self._speed_acc * dt_s)
        elif self.mode == "stopping":
            self.twist = self.twist - clip_norm(self.twist, self._stop_decel * dt_s)
            if np.linalg.norm(self.twist) < 1e-6:
                self.halt()
        else:
            self.twist = np.zeros(6)
        twin.step_twist(self.twist)

    def _servo(self, dt_s: float) -> None:
        pos, rot = self.twin.tcp_pose_matrix()
        error = np.concatenate([self.goal[:3] - pos, rotation_error(rotvec_to_matrix(self.goal[3:]), rot)])
        gain, lookahead_s = self._servo_gain, self._servo_lookahead_s
        twist = self.twist + dt_s * gain * (error - lookahead_s * self.twist)
        self.twist = np.concatenate(
            [clip_norm(twist[:3], self._goal_speed[0]), clip_norm(twist[3:], self._goal_speed[1])]
        )

    def _track_goal(self, now_s: float) -> None:
        s = self.settings
        pos, rot = self.twin.tcp_pose_matrix()
        error = np.concatenate([self.goal[:3] - pos, rotation_error(rotvec_to_matrix(self.goal[3:]), rot)])
        gain = s.tracking_gain_per_s
        self.twist = np.concatenate(
            [clip_norm(gain * error[:3], self._goal_speed[0]), clip_norm(gain * error[3:], self._goal_speed[1])]
        )
        arrived = (
            np.linalg.norm(error[:3]) < s.arrive_tolerance_m and np.linalg.norm(error[3:]) < s.arrive_tolerance_rad
        )
        if not arrived and now_s > self._movel_deadline_s:
            self._log_event(f"movel ended {np.linalg.norm(error[:3]) * 1e3:.1f} mm from its target")
            arrived = True
        if arrived:
            self.halt()

"""Scripted people clipping the fuse: with the bilateral leader (deliberate force) and with a VR controller (pose).

Both: open the gripper above the fuse, lower until the housing touches the fuse top, close, lift, carry it over
the rail's seat, lower onto the clip, press until it snaps (bilateral: a 25 N push; VR: aim 5 cm below, which
the 500 N/m impedance turns into ~25 N), open the gripper and retreat.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator, ScriptedPoseOperator
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec

PALM_ABOVE_TCP_M = 0.075  # the gripper housing's lower face, above the tcp site
FUSE_HEIGHT_M = 0.09


@dataclass
class FuseOperatorParams:
    carry_height_m: float = 0.13  # tcp height while carrying
    hand_stiffness_n_m: float = 250.0
    hand_damping_ns_m: float = 15.0
    max_hand_force_n: float = 30.0
    wrist_stiffness_nm_rad: float = 6.0
    wrist_damping_nms_rad: float = 0.3
    touch_force_n: float = 3.0
    press_force_n: float = 25.0
    vr_press_depth_m: float = 0.05
    vr_max_step_m: float = 0.012  # how far the controller leads the tcp per 20 ms (~6 N of impedance pull)
    close_time_s: float = 0.6
    release_time_s: float = 0.5


class _FusePhases:
    """The phase machine shared by both styles: a tcp target point, a gripper command and a vertical intent."""

    def __init__(self, seed: int = 0, params: FuseOperatorParams | None = None) -> None:
        self.params = params or FuseOperatorParams()
        super().__init__(seed)

    def reset(self) -> None:
        self.phase, self._since = "approach", 0.0

    def _go(self, phase: str, time_s: float) -> None:
        self.phase, self._since = phase, time_s

    def plan(self, obs: OperatorInput) -> tuple[np.ndarray, float, str]:
        """(tcp target (3,), gripper, vertical mode: 'spring' | 'touch' | 'press' | 'hold')."""
        p, g = self.params, obs.goal
        tcp, t = obs.tcp_pose[:3], obs.time_s
        slow = np.linalg.norm(obs.tcp_twist[:3]) < 0.01
        contact = obs.tcp_wrench[2] < -2.0
        top, seat = g["fuse_top"], g["seat"]
        on_plate_tcp_z = seat[2] + 0.006 + FUSE_HEIGHT_M - PALM_ABOVE_TCP_M
        if self.phase == "approach":
            # Fingertips clear of the fuse top before the open fingers come down around it.
            target = np.array([top[0], top[1], top[2] + 0.02])
            if np.linalg.norm(target - tcp) < 0.002 and slow:
                self._go("descend", t)
            return target, 0.0, "spring"
        if self.phase == "descend":
            target = np.array([top[0], top[1], top[2] - PALM_ABOVE_TCP_M])
            if contact and tcp[2] < target[2] + 0.005:
                self._go("grasp", t)
            return target, 0.0, "touch"
        if self.phase == "grasp":
            if t - self._since > p.close_time_s:
                self._go("lift", t)
            return tcp.copy(), 1.0, "hold"
        if self.phase == "lift":
            target = np.array([tcp[0], tcp[1], p.carry_height_m])
            if tcp[2] > p.carry_height_m - 0.01:
                self._go("transfer", t)
            return target, 1.0, "spring"
        if self.phase == "transfer":
            target = np.array([seat[0], seat[1], p.carry_height_m])
            if np.linalg.norm(target[:2] - tcp[:2]) < 0.0015 and slow:
                self._go("lower", t)
            return target, 1.0, "spring"
        if self.phase == "lower":
            target = np.array([seat[0], seat[1], on_plate_tcp_z])
            if contact and tcp[2] < on_plate_tcp_z + 0.003:
                self._go("press", t)
            return target, 1.0, "touch"
        if self.phase == "press":
            if bool(g["snapped"]):
                self._go("release", t)
            return np.array([seat[0], seat[1], on_plate_tcp_z]), 1.0, "press"
        if self.phase == "release":
            if t - self._since > p.release_time_s:
                self._go("retreat", t)
            return tcp.copy(), 0.0, "hold"
        return np.array([tcp[0], tcp[1], p.carry_height_m]), 0.0, "spring"


class FuseClippingOperator(_FusePhases, ScriptedOperator):
    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, gripper, mode = self.plan(obs)
        velocity = obs.tcp_twist[:3]
        force = p.hand_stiffness_n_m * (target - obs.tcp_pose[:3]) - p.hand_damping_ns_m * velocity
        if mode == "touch":
            force[2] = -p.touch_force_n
        elif mode == "press":
            force[2] = -p.press_force_n
        elif mode == "hold":
            force = -p.hand_damping_ns_m * velocity
        norm = float(np.linalg.norm(force))
        if norm > p.max_hand_force_n:
            force *= p.max_hand_force_n / norm
        torque = self.hold_orientation(obs, p.wrist_stiffness_nm_rad, p.wrist_damping_nms_rad)
        return np.concatenate([force, torque]), gripper


class FuseClippingVROperator(_FusePhases, ScriptedPoseOperator):
    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, gripper, mode = self.plan(obs)
        tcp = obs.tcp_pose[:3]
        step = target - tcp
        norm = float(np.linalg.norm(step))
        if mode in ("spring", "touch") and norm > p.vr_max_step_m:
            # A hand moves the controller continuously.
            target = tcp + step * p.vr_max_step_m / norm
        if mode == "touch":
            target[2] -= 0.006  # a few N into the contact
        elif mode == "press":
            target[2] -= p.vr_press_depth_m
        rotvec = unwrap_rotvec(matrix_to_rotvec(obs.goal["tool_rotation"]), obs.tcp_pose[3:])
        return np.concatenate([target, rotvec]), gripper

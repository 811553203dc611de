"""Scripted people picking a part and placing it with force: fuse clipping and fan insertion, both styles.

Phases: open above the part; lower until the gripper housing touches the part top; close; lift; carry the part
over its place (aiming with the part's own position in the hand); lower onto the entry (the clip plate, the
rib's top); push (bilateral: a deliberate force; VR: aim below, which the 500 N/m impedance turns into force)
until the task is done (clip snapped, prongs seated); open; retreat.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator, ScriptedPoseOperator
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec

PALM_ABOVE_TCP_M = 0.075  # the gripper housing's lower face, above the tcp site


@dataclass
class PickPlaceParams:
    carry_height_m: float = 0.13  # tcp height while carrying
    align_tolerance_m: float = 0.0015  # part-to-place horizontal error before lowering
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


class _PickPlacePhases:
    """The phase machine shared by both styles: a tcp target point, a gripper command and a vertical intent."""

    def __init__(self, seed: int = 0, params: PickPlaceParams | None = None) -> None:
        self.params = params or self.default_params()
        super().__init__(seed)

    @staticmethod
    def default_params() -> PickPlaceParams:
        return PickPlaceParams()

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
        top, bottom = g["part_top"], g["part_bottom"]
        hand_offset = tcp - bottom  # the part's bottom as held in the hand
        if self.phase == "approach":
            # Fingertips clear of the part top before the open fingers come down around it.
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
        place, entry = g["place"], g["entry"]
        if self.phase == "transfer":
            target = np.array([place[0] + hand_offset[0], place[1] + hand_offset[1], p.carry_height_m])
            if np.linalg.norm(place[:2] - bottom[:2]) < p.align_tolerance_m and slow:
                self._go("lower", t)
            return target, 1.0, "spring"
        if self.phase == "lower":
            target = np.concatenate([place[:2] + hand_offset[:2], [entry[2] + hand_offset[2]]])
            if bool(g["done"]):  # well aligned, it went home without a push
                self._go("release", t)
            elif contact and bottom[2] < entry[2] + 0.003:
                self._go("press", t)
            return target, 1.0, "touch"
        if self.phase == "press":
            if bool(g["done"]):
                self._go("release", t)
            return np.concatenate([place[:2] + hand_offset[:2], [entry[2] + hand_offset[2]]]), 1.0, "press"
        if self.phase == "release":
            if t - self._since > p.release_time_s:
                self._go("retreat", t)
            return tcp.copy(), 0.0, "hold"
        return np.array([tcp[0], tcp[1], p.carry_height_m]), 0.0, "spring"


class _BilateralPickPlace(_PickPlacePhases, ScriptedOperator):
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


class _VRPickPlace(_PickPlacePhases, ScriptedPoseOperator):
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


class FuseClippingOperator(_BilateralPickPlace):
    """Bilateral: a deliberate 25 N push snaps the 15 N clip."""


class FuseClippingVROperator(_VRPickPlace):
    """VR: aim 5 cm below the clip plate (~25 N of impedance push)."""


def _fan_params() -> PickPlaceParams:
    # The slot leaves 0.5 mm a side: align finely, then push gently (the prongs only have to slide).
    return PickPlaceParams(align_tolerance_m=0.0003, press_force_n=6.0, vr_press_depth_m=0.012)


class FanInsertionOperator(_BilateralPickPlace):
    default_params = staticmethod(_fan_params)


class FanInsertionVROperator(_VRPickPlace):
    default_params = staticmethod(_fan_params)

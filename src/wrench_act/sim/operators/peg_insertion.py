"""A scripted person inserting the peg through the bilateral leader, with deliberate wrenches.

Phases: move above the hole; descend until contact; press with a controlled force while centring the peg
laterally (a light spiral search if it does not drop in); hold once inserted.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator


@dataclass
class PegOperatorParams:
    """The person's hand, as gains on what they see (N/m, Ns/m, N, m, s)."""

    hand_stiffness_n_m: float = 250.0
    hand_damping_ns_m: float = 15.0
    max_hand_force_n: float = 15.0
    wrist_stiffness_nm_rad: float = 6.0
    wrist_damping_nms_rad: float = 0.3
    hover_height_m: float = 0.015  # peg tip above the hole entrance before descending
    align_tolerance_m: float = 0.0003  # tip-to-axis distance that counts as above the hole
    descend_force_n: float = 6.0
    insert_force_n: float = 12.0
    lateral_stiffness_n_m: float = 1500.0  # centring spring while pressing
    max_lateral_force_n: float = 6.0
    contact_force_n: float = 2.0  # |fz| that signals contact
    search_force_n: float = 1.5  # lighter press while sweeping for the hole on its rim
    search_radius_m: float = 0.0015
    search_period_s: float = 0.8
    aim_noise_m: float = 0.0002  # how well the person judges the hole position


class PegInsertionOperator(ScriptedOperator):
    def __init__(self, seed: int = 0, params: PegOperatorParams | None = None) -> None:
        self.params = params or PegOperatorParams()
        super().__init__(seed)

    def reset(self) -> None:
        self.phase = "approach"
        self._aim_offset: np.ndarray | None = None
        self._phase_start_s = 0.0

    def _enter(self, phase: str, time_s: float) -> None:
        self.phase, self._phase_start_s = phase, time_s

    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        if self._aim_offset is None:
            self._aim_offset = self.rng.normal(0.0, p.aim_noise_m, size=2)
        hole, tip = obs.goal["hole_top"], obs.goal["peg_tip"]
        aim_xy = hole[:2] + self._aim_offset
        lateral_error = aim_xy - tip[:2]
        depth = hole[2] - tip[2]
        velocity = obs.tcp_twist[:3]
        force = np.zeros(3)

        if self.phase == "approach":
            target = np.array([aim_xy[0], aim_xy[1], hole[2] + p.hover_height_m])
            force = p.hand_stiffness_n_m * (target - tip) - p.hand_damping_ns_m * velocity
            settled = np.linalg.norm(velocity) < 0.005
            if np.linalg.norm(lateral_error) < p.align_tolerance_m and abs(target[2] - tip[2]) < 0.003 and settled:
                self._enter("descend", obs.time_s)
        elif self.phase in ("descend", "insert"):
            lateral = p.lateral_stiffness_n_m * lateral_error - p.hand_damping_ns_m * velocity[:2]
            on_rim = self.phase == "insert" and depth < 0.002
            if on_rim:
                # Pressed on the rim: press lightly and sweep a growing spiral so the peg finds the hole.
                t = obs.time_s - self._phase_start_s
                angle = 2.0 * np.pi * t / p.search_period_s
                radius = p.search_radius_m * min(1.0, t / (3.0 * p.search_period_s))
                offset = radius * np.array([np.cos(angle), np.sin(angle)])
                lateral += p.lateral_stiffness_n_m * offset
            force[:2] = np.clip(lateral, -p.max_lateral_force_n, p.max_lateral_force_n)
            if self.phase == "descend":
                pressing = p.descend_force_n
            else:
                pressing = p.search_force_n if on_rim else p.insert_force_n
            force[2] = -pressing
            in_contact = obs.tcp_wrench[2] < -p.contact_force_n or depth > 0.0
            if self.phase == "descend" and in_contact:
                self._enter("insert", obs.time_s)
            if depth >= 0.025:
                self._enter("hold", obs.time_s)
        else:  # hold: keep the peg seated with a light push
            force[2] = -p.descend_force_n
            force[:2] = -p.hand_damping_ns_m * velocity[:2]

        norm = float(np.linalg.norm(force))
        if norm > p.max_hand_force_n:
            force *= p.max_hand_force_n / norm
        torque = self.hold_orientation(obs, p.wrist_stiffness_nm_rad, p.wrist_damping_nms_rad)
        return np.concatenate([force, torque]), 1.0

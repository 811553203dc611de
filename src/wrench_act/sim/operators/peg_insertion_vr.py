"""A scripted person inserting the peg with a VR controller: pose targets through the impedance controller.

Phases: point above the hole; lower the peg to the entrance once aligned; aim below the hole floor so the
impedance spring presses (Kp times the offset); sweep a small spiral while the peg sits on the rim; hold.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedPoseOperator
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec


@dataclass
class PegVROperatorParams:
    """Targets the person points at (m, s)."""

    hover_height_m: float = 0.015  # peg tip above the hole entrance before descending
    max_step_m: float = 0.004  # how far ahead of the TCP the target leads per 20 ms (hand speed 0.2 m/s)
    align_tolerance_m: float = 0.0003
    press_depth_m: float = 0.02  # target this far below the final depth: ~10 N at Kp = 500 N/m
    search_radius_m: float = 0.0015
    search_period_s: float = 0.8
    aim_noise_m: float = 0.0002


class PegInsertionVROperator(ScriptedPoseOperator):
    def __init__(self, seed: int = 0, params: PegVROperatorParams | None = None) -> None:
        self.params = params or PegVROperatorParams()
        super().__init__(seed)

    def reset(self) -> None:
        self.phase = "approach"
        self._aim_offset: np.ndarray | None = None
        self._phase_start_s = 0.0

    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        if self._aim_offset is None:
            self._aim_offset = self.rng.normal(0.0, p.aim_noise_m, size=2)
        hole, tip = obs.goal["hole_top"], obs.goal["peg_tip"]
        tcp = obs.tcp_pose[:3]
        tip_to_tcp = tcp - tip
        aim_xy = hole[:2] + self._aim_offset
        lateral_error = aim_xy - tip[:2]
        depth = hole[2] - tip[2]

        if self.phase == "approach":
            tip_target = np.array([aim_xy[0], aim_xy[1], hole[2] + p.hover_height_m])
            settled = np.linalg.norm(obs.tcp_twist[:3]) < 0.005
            if np.linalg.norm(lateral_error) < p.align_tolerance_m and abs(tip_target[2] - tip[2]) < 0.003 and settled:
                self.phase, self._phase_start_s = "insert", obs.time_s
        elif self.phase == "insert":
            tip_target = np.array([aim_xy[0], aim_xy[1], hole[2] - 0.025 - p.press_depth_m])
            if depth < 0.002 and obs.time_s - self._phase_start_s > 0.3:
                t = obs.time_s - self._phase_start_s
                angle = 2.0 * np.pi * t / p.search_period_s
                radius = p.search_radius_m * min(1.0, t / (3.0 * p.search_period_s))
                tip_target[:2] += radius * np.array([np.cos(angle), np.sin(angle)])
            if depth >= 0.025:
                self.phase = "hold"
        else:
            tip_target = np.array([tip[0], tip[1], hole[2] - 0.025 - p.press_depth_m / 2.0])

        target = tip_target + tip_to_tcp
        # A hand moves the controller continuously: lead the TCP by at most max_step_m laterally.
        step = target[:2] - tcp[:2]
        norm = float(np.linalg.norm(step))
        if norm > p.max_step_m:
            target[:2] = tcp[:2] + step * p.max_step_m / norm
        target[2] = max(target[2], tcp[2] - p.max_step_m) if self.phase == "approach" else target[2]
        rotvec = unwrap_rotvec(matrix_to_rotvec(obs.goal["tool_rotation"]), obs.tcp_pose[3:])
        return np.concatenate([target, rotvec]), 1.0

"""Scripted people writing a line: with the bilateral leader (deliberate force) and with a VR controller (pose).

Both: move above the line's start, touch down, draw along +x at a steady hand speed while pressing lightly, and
lift once the line is long enough.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator, ScriptedPoseOperator
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec


@dataclass
class PenOperatorParams:
    hover_m: float = 0.01  # pen tip above the paper before touching down
    press_force_n: float = 3.0  # inside the 1-12 N writing band
    touch_force_n: float = 1.0  # a gentle touch-down
    draw_speed_m_s: float = 0.02
    hand_stiffness_n_m: float = 250.0
    hand_damping_ns_m: float = 15.0
    max_hand_force_n: float = 10.0
    wrist_stiffness_nm_rad: float = 6.0
    wrist_damping_nms_rad: float = 0.3
    margin_m: float = 0.01  # draw this much beyond the required length
    vr_press_depth_m: float = 0.006  # VR: aim this far into the paper (Kp 500 N/m -> 3 N)
    vr_max_step_m: float = 0.004


def _phase_update(op, obs: OperatorInput, p: PenOperatorParams) -> tuple[np.ndarray, float]:
    """Shared phase logic: returns the pen-tip target point and the depth of the tip above the paper."""
    goal = obs.goal
    paper_z = goal["paper_top"][2]
    tip = goal["pen_tip"]
    height = tip[2] - paper_z
    start = goal["line_start"]
    if op.phase == "approach":
        target = np.array([start[0], start[1], paper_z + p.hover_m])
        if np.linalg.norm(target - tip) < 0.002 and np.linalg.norm(obs.tcp_twist[:3]) < 0.01:
            op.phase = "touch"
    elif op.phase == "touch":
        target = np.array([start[0], start[1], paper_z])
        if height < 0.0005:
            op.phase, op.draw_start_s, op.draw_x0 = "draw", obs.time_s, tip[0]
    elif op.phase == "draw":
        x = op.draw_x0 + p.draw_speed_m_s * (obs.time_s - op.draw_start_s)
        target = np.array([x, start[1], paper_z])
        required = 0.05 + p.margin_m
        if float(goal["line_length_m"]) >= required:
            op.phase = "lift"
    else:
        target = np.array([tip[0], tip[1], paper_z + 0.03])
    return target, height


class _PenPhases:
    """Phase state shared by both pen operators."""

    def __init__(self, seed: int = 0, params: PenOperatorParams | None = None) -> None:
        self.params = params or PenOperatorParams()
        super().__init__(seed)

    def reset(self) -> None:
        self.phase, self.draw_start_s, self.draw_x0 = "approach", 0.0, 0.0


class PenWritingOperator(_PenPhases, ScriptedOperator):
    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, _ = _phase_update(self, obs, p)
        tip = obs.goal["pen_tip"]
        velocity = obs.tcp_twist[:3]
        force = p.hand_stiffness_n_m * (target - tip) - p.hand_damping_ns_m * velocity
        if self.phase == "touch":
            force[2] = -p.touch_force_n
        elif self.phase == "draw":
            force[2] = -p.press_force_n
            if self.phase == "draw":
                # Feed-forward against the pen's sliding friction so the hand keeps the drawing speed.
                force[0] += 0.3 * p.press_force_n
        norm = float(np.linalg.norm(force))
        if norm > p.max_hand_force_n:
            force *= p.max_hand_force_n / norm
        torque = self.hold_orientation(obs, p.wrist_stiffness_nm_rad, p.wrist_damping_nms_rad)
        return np.concatenate([force, torque]), 1.0


class PenWritingVROperator(_PenPhases, ScriptedPoseOperator):
    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, _ = _phase_update(self, obs, p)
        if self.phase in ("touch", "draw"):
            target[2] -= p.vr_press_depth_m
        tcp = obs.tcp_pose[:3]
        tcp_target = target + (tcp - obs.goal["pen_tip"])
        step = tcp_target - tcp
        norm = float(np.linalg.norm(step))
        if self.phase == "approach" and norm > p.vr_max_step_m:
            tcp_target = tcp + step * p.vr_max_step_m / norm
        rotvec = unwrap_rotvec(matrix_to_rotvec(obs.goal["tool_rotation"]), obs.tcp_pose[3:])
        return np.concatenate([tcp_target, rotvec]), 1.0

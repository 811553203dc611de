"""A scripted person inserting the peg with a VR controller: pose targets through the impedance controller.

The person sees what a camera policy sees, the hole judged to about one wrist-camera pixel at 96 x 128, and feels
nothing: the VR style has no force feedback. Every decision is a rule on the pose and the judged hole position,
never on a timer:

- in free space, away from the aim point: point above it and settle;
- above the aim point: point below the hole floor, so that the impedance spring presses the peg down;
- on the surface beside the hole: press lightly and sweep the peg back and forth along both of the hole's axes
  around the aim point (`search.py`) until it drops in;
- in the hole: press it down; seated: hold it.
"""

from dataclasses import dataclass, field

import numpy as np

from wrench_act.sim.operators.base import OperatorInput, ScriptedPoseOperator
from wrench_act.sim.operators.search import RasterSearchParams, raster_search_velocity
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec


@dataclass
class PegVROperatorParams:
    """Targets the person points at (m, m/s)."""

    hover_height_m: float = 0.015  # peg tip above the hole entrance before descending
    hover_band_m: float = 0.003  # tip at most this above the hover height counts as at it
    max_step_m: float = 0.004  # how far ahead of the TCP the target leads per 20 ms (hand speed 0.2 m/s)
    align_tolerance_m: float = 0.0005  # tip-to-aim distance that counts as above the aim point, to start descending
    descend_tolerance_m: float = 0.001  # tip-to-aim distance within which a descent that has started goes on
    settled_speed_m_s: float = 0.005  # TCP speed below which the hand has come to rest; moving down above it
    descend_step_m: float = 0.002  # how far below the tip the target leads while lowering it onto the surface
    press_depth_m: float = 0.02  # target this far below the final depth: ~10 N at Kp = 500 N/m
    surface_band_m: float = 0.002  # tip at most this above the hole entrance is on the surface (its height is known)
    in_hole_depth_m: float = 0.002  # tip this far below the entrance: the peg is in the hole
    seated_depth_m: float = 0.025  # tip this far below the entrance: the peg is seated
    # While searching, the target leads the tip along each axis of the sweep by this much (1.5 N at Kp = 500 N/m,
    # past sliding friction) and sits this far below the surface (a light 2 N press).
    search_lead_m: float = 0.003
    search_press_depth_m: float = 0.004
    search_tracking_s: float = 0.1  # extra lead per m/s of sliding-velocity error (s)
    search: RasterSearchParams = field(default_factory=RasterSearchParams)
    # Hole position judged from the image (m, per axis, one sigma): see PegOperatorParams.aim_noise_m.
    aim_noise_m: float = 0.001


class PegInsertionVROperator(ScriptedPoseOperator):
    def __init__(self, seed: int = 0, params: PegVROperatorParams | None = None) -> None:
        self.params = params or PegVROperatorParams()
        super().__init__(seed)

    def reset(self) -> None:
        self.phase = "approach"  # the rule that acted last (for tests and plots; no decision reads it)
        self._aim_offset: np.ndarray | None = None

    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        if self._aim_offset is None:
            self._aim_offset = self.rng.normal(0.0, p.aim_noise_m, size=2)
        hole, tip = obs.goal["hole_top"], obs.goal["peg_tip"]
        tcp = obs.tcp_pose[:3]
        aim_xy = hole[:2] + self._aim_offset
        to_aim = aim_xy - tip[:2]
        depth = hole[2] - tip[2]
        hover_z = hole[2] + p.hover_height_m
        press_z = hole[2] - p.seated_depth_m - p.press_depth_m
        velocity = obs.tcp_twist[:3]

        if depth >= p.seated_depth_m:
            self.phase = "hold"
            tip_target = np.array([tip[0], tip[1], hole[2] - p.seated_depth_m - p.press_depth_m / 2.0])
        elif depth > p.in_hole_depth_m:
            self.phase = "insert"
            tip_target = np.array([tip[0], tip[1], press_z])
        elif depth > -p.surface_band_m:
            self.phase = "search"
            slide = raster_search_velocity(tip[:2] - aim_xy, velocity[:2], p.search)
            lead = p.search_lead_m * np.sign(slide) + p.search_tracking_s * (slide - velocity[:2])
            tip_target = np.array([*(tip[:2] + lead), hole[2] - p.search_press_depth_m])
        else:
            off_aim = float(np.linalg.norm(to_aim))
            at_hover = tip[2] < hover_z + p.hover_band_m
            starting = off_aim < p.align_tolerance_m and at_hover and np.linalg.norm(velocity) < p.settled_speed_m_s
            moving_down = at_hover and velocity[2] < -p.settled_speed_m_s
            going_down = off_aim < p.descend_tolerance_m and (moving_down or depth > -p.hover_height_m / 2.0)
            if starting or going_down:
                self.phase = "descend"
                # Lowered at a hand's pace, so the peg meets the surface slowly.
                tip_target = np.array([aim_xy[0], aim_xy[1], max(press_z, tip[2] - p.descend_step_m)])
            else:
                self.phase = "approach"
                tip_target = np.array([aim_xy[0], aim_xy[1], hover_z])

        target = tip_target + (tcp - tip)
        # A hand moves the controller continuously: lead the TCP by at most max_step_m laterally, and downwards
        # too in free space.
        step = target[:2] - tcp[:2]
        norm = float(np.linalg.norm(step))
        if norm > p.max_step_m:
            target[:2] = tcp[:2] + step * p.max_step_m / norm
        if self.phase == "approach":
            target[2] = max(target[2], tcp[2] - p.max_step_m)
        rotvec = unwrap_rotvec(matrix_to_rotvec(obs.goal["tool_rotation"]), obs.tcp_pose[3:])
        return np.concatenate([target, rotvec]), 1.0

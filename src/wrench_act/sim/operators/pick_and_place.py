"""Scripted people picking a part and placing it with force: fuse clipping and fan insertion, both styles.

What the person knows is what a camera policy can know: the part's and the place's positions judged from the
wrist camera's image, each with an error at the scale of one pixel at 96 x 128 (as for the peg); the place only
while it is in that image's view, since the policy sees one frame (it leaves the view at the pick and comes back
part way along the carry; the part's foot is in view from the first frame), and before that where it is in the
nominal scene; the part as held in the hand, the finger closure, and the felt wrench and the arm's pose. Every
decision is a rule on those, never on a timer, so that a policy seeing the same can predict the next action:

- come over the part along a funnel (the fingertips' height above the part top grows with the horizontal distance
  to it, up to the carry height), so that the open fingers stay clear of the part until they are above it; then
  lower until the gripper housing touches the part top;
- close; lift once the fingers have closed on the part;
- carry the part to the aim point of its place along a funnel: the hand's height above the entry (the clip plate,
  the rib's top) is a continuous function of the part's horizontal distance to the aim, so the part comes down
  as it closes in, without waiting on an alignment threshold, and lands on the entry near the aim;
- on the entry: press (bilateral: a push that grows a step beyond what is felt, up to a cap; VR: aim below,
  which the 500 N/m impedance turns into force) until the task is done (clip snapped, prongs seated); where
  set, ease the push off a step per period below what is felt, as a hand lets go of a push after the click.
  Where the fit is finer than the aim (the fan's 0.5 mm a side), first slide back and forth across the fit on
  the entry until the part drops in (`search.py`'s raster, along the fit's axis);
- open; retreat once the fingers are open.
"""

import abc
from dataclasses import dataclass, replace

import numpy as np

from wrench_act.control.impedance import ImpedanceGains
from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator, ScriptedPoseOperator
from wrench_act.sim.operators.search import RasterSearchParams, raster_search_velocity
from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec

PALM_ABOVE_TCP_M = 0.075  # the gripper housing's lower face, above the tcp site


@dataclass
class PickPlaceParams:
    """The person's hand and eyes (m, N, N/m, Ns/m, s; closure 0 open .. 1 closed)."""

    carry_height_m: float = 0.13  # tcp height while carrying
    approach_clearance_m: float = 0.02  # the fingertips above the part top when the fingers are over it
    # Hovering over the part, to come down on it: the tcp within `hover_tolerance_m` of the point over the part,
    # moving below `hover_speed_m_s`. A VR person holds a softer follower (the impedance law's 500 N/m against the
    # hand's 1000 N/m), which a push moves twice as far and as fast.
    hover_tolerance_m: float = 0.002
    hover_speed_m_s: float = 0.01
    # At rest on a surface (the part's top, to close on it; the seat, to ease the press): the tcp below this speed.
    # Touching, the follower is held by the contact in both styles.
    rest_speed_m_s: float = 0.01
    # The funnel: the part's bottom is aimed `funnel_slope` m above the entry per m of horizontal distance to the aim
    # beyond `funnel_flat_m`; within it, into the entry to touch it, the touch fading out over `funnel_touch_ramp_m`.
    # The approach to the part follows the same slope, the fingertips above the part top.
    funnel_slope: float = 1.5
    funnel_flat_m: float = 0.001
    funnel_touch_ramp_m: float = 0.001
    hand_stiffness_n_m: float = 250.0
    hand_damping_ns_m: float = 15.0
    max_hand_force_n: float = 30.0
    wrist_stiffness_nm_rad: float = 6.0
    wrist_damping_nms_rad: float = 0.3
    touch_force_n: float = 3.0
    press_force_n: float = 25.0  # the press's cap
    press_step_n: float = 1.0  # each control period the press grows this much beyond the felt push
    # Once the task is done and the part rests on its seat, the push eases off to this much below the felt push
    # each control period, and the fingers open when the felt push is below the touch force; None: open at once.
    ease_step_n: float | None = None
    # The impedance spring the VR person pulls on: the pose follower's vertical Kp.
    vr_stiffness_n_m: float = ImpedanceGains().kp_linear_n_m[2]
    vr_press_depth_m: float = 0.05
    vr_touch_depth_m: float = 0.006  # how far below a contact the controller is held to touch it (~3 N)
    vr_max_step_m: float = 0.012  # how far the controller leads the tcp per 20 ms (~6 N of impedance pull)
    vr_slide_lead_m: float = 0.008  # how far the controller leads the tcp along a slide (~4 N of impedance pull)
    grasp_closure: float = 0.6  # finger closure at which the fingers hold the part (both parts settle at 0.67)
    open_closure: float = 0.1  # finger closure below which the fingers stand clear of the part
    # How well the person judges a position from what they see (m, per axis, one sigma): one 96 x 128 wrist-camera
    # pixel spans 1.6 mm at the hover height.
    aim_noise_m: float = 0.001
    # What the wrist camera's image shows: its width / height (the recipes' 128 x 96), less a margin at its edges
    # (a fraction of the half height) where the object would be cut off.
    view_aspect: float = 128.0 / 96.0
    view_margin: float = 0.1
    # A slide across the fit on the entry, for a fit finer than the aim; None: the entry takes the aim's error.
    entry_search: RasterSearchParams | None = None
    entry_search_axis: int = 0  # the base-frame axis across the fit (0 = x)
    entry_drop_m: float = 0.002  # part bottom this far below the entry: it has dropped into the fit
    slide_push_n: float = 3.0  # push along the slide: past sliding friction (0.8 x the 3 N touch), with a margin
    slide_tracking_ns_m: float = 100.0  # force per m/s of sliding-velocity error


def felt_push_n(obs: OperatorInput) -> float:
    """The downward push the F/T reads (N): the entry pushing back on the part."""
    return -float(obs.tcp_wrench[2])


def eased_push_n(obs: OperatorInput, p: PickPlaceParams) -> float:
    """The push one step below the felt one, never a pull (N)."""
    return max(felt_push_n(obs) - (p.ease_step_n or 0.0), 0.0)


class _PickPlacePhases(abc.ABC):
    """The phase machine shared by both styles: a tcp target point, a gripper command and a vertical intent."""

    def __init__(self, seed: int = 0, params: PickPlaceParams | None = None) -> None:
        self.params = params or self.default_params()
        super().__init__(seed)

    @staticmethod
    def default_params() -> PickPlaceParams:
        return PickPlaceParams()

    def reset(self) -> None:
        self.phase = "approach"
        self._part_aim: np.ndarray | None = None
        self._place_aim: np.ndarray | None = None
        self.slide_velocity = np.zeros(2)  # desired sliding velocity (m/s, base frame xy) while searching

    def located(self, goal: dict[str, np.ndarray], name: str) -> np.ndarray:
        """Where the person takes goal point `name` to be (m, base frame): where it is while the wrist camera's image
        shows it (`Ur5eTwin.goal`'s `<name>_in_wrist`), else where it is in the nominal scene (`<name>_prior`)."""
        p = self.params
        right, up, depth_m = goal[f"{name}_in_wrist"]
        inside = 1.0 - p.view_margin
        in_view = depth_m > 0.0 and abs(up) <= inside and abs(right) <= p.view_aspect * inside
        return goal[name] if in_view else goal[f"{name}_prior"]

    @abc.abstractmethod
    def touch_depth_m(self) -> float:
        """How far below a surface the hand is aimed to touch it with about the touch force (m)."""

    def plan(self, obs: OperatorInput) -> tuple[np.ndarray, float, str]:
        """(tcp target (3,), gripper, vertical mode: 'spring' | 'touch' | 'slide' | 'press' | 'ease' | 'hold')."""
        p, g = self.params, obs.goal
        if self._part_aim is None:
            self._part_aim = self.rng.normal(0.0, p.aim_noise_m, size=2)
            self._place_aim = self.rng.normal(0.0, p.aim_noise_m, size=2)
        tcp = obs.tcp_pose[:3]
        speed = float(np.linalg.norm(obs.tcp_twist[:3]))
        slow = speed < p.rest_speed_m_s
        contact = obs.tcp_wrench[2] < -2.0
        top, bottom = g["part_top"], g["part_bottom"]
        hand_offset = tcp - bottom  # the part's bottom as held in the hand
        if self.phase == "approach":
            # Fingertips clear of the part top before the open fingers come down around it.
            over_part = np.array([*(top[:2] + self._part_aim), top[2] + p.approach_clearance_m])
            if np.linalg.norm(over_part - tcp) < p.hover_tolerance_m and speed < p.hover_speed_m_s:
                self.phase = "descend"
            beyond = max(float(np.linalg.norm(over_part[:2] - tcp[:2])) - p.funnel_flat_m, 0.0)
            height = min(over_part[2] + p.funnel_slope * beyond, max(p.carry_height_m, over_part[2]))
            return np.array([*over_part[:2], height]), 0.0, "spring"
        if self.phase == "descend":
            target = np.array([*(top[:2] + self._part_aim), top[2] - PALM_ABOVE_TCP_M])
            # Close once resting on the part top: the touch a policy that comes down slowly also reaches.
            if contact and slow and tcp[2] < target[2] + 0.005:
                self.phase = "grasp"
            return target, 0.0, "touch"
        if self.phase == "grasp":
            if obs.gripper_pos >= p.grasp_closure:
                self.phase = "lift"
            return tcp.copy(), 1.0, "hold"
        if self.phase == "lift":
            target = np.array([tcp[0], tcp[1], p.carry_height_m])
            if tcp[2] > p.carry_height_m - 0.01:
                self.phase = "place"
            return target, 1.0, "spring"
        aim = self.located(g, "place")[:2] + self._place_aim
        entry_z = g["entry"][2]
        over_aim = np.concatenate([aim + hand_offset[:2], [entry_z + hand_offset[2]]])
        dropped = bottom[2] < entry_z - p.entry_drop_m
        if self.phase == "place":
            if bool(g["done"]):  # well aligned, it went home without a push
                self.phase = "release"
            elif dropped:  # aligned well enough to drop into the fit without touching its entry: push it home
                self.phase = "press"
            elif contact and bottom[2] < entry_z + 0.003:
                self.phase = "search" if p.entry_search is not None else "press"
            off_aim = float(np.linalg.norm(aim - bottom[:2]))
            beyond = max(off_aim - p.funnel_flat_m, 0.0)
            touch = self.touch_depth_m() * max(1.0 - beyond / p.funnel_touch_ramp_m, 0.0)
            above_entry = p.funnel_slope * beyond - touch
            height = min(entry_z + hand_offset[2] + above_entry, p.carry_height_m)
            return np.array([*(aim + hand_offset[:2]), height]), 1.0, "spring"
        if self.phase == "search":
            if dropped:
                self.phase = "press"
            axis = p.entry_search_axis
            offset = np.zeros(2)
            offset[0] = bottom[axis] - aim[axis]
            velocity = np.array([obs.tcp_twist[axis], 0.0])
            slide = np.zeros(2)
            slide[axis] = raster_search_velocity(offset, velocity, p.entry_search)[0]
            self.slide_velocity = slide
            return over_aim, 1.0, "slide"
        if self.phase == "press":
            if bool(g["done"]) and p.ease_step_n is None:
                self.phase = "release"
            elif bool(g["done"]) and slow:  # the part has come to rest on its seat under the full push
                self.phase = "ease"
            return over_aim, 1.0, "press"
        if self.phase == "ease":
            if felt_push_n(obs) < p.touch_force_n:
                self.phase = "release"
            return over_aim, 1.0, "ease"
        if self.phase == "release":
            if obs.gripper_pos < p.open_closure:
                self.phase = "retreat"
            return tcp.copy(), 0.0, "hold"
        return np.array([tcp[0], tcp[1], p.carry_height_m]), 0.0, "spring"


class _BilateralPickPlace(_PickPlacePhases, ScriptedOperator):
    def touch_depth_m(self) -> float:
        return self.params.touch_force_n / self.params.hand_stiffness_n_m

    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, gripper, mode = self.plan(obs)
        velocity = obs.tcp_twist[:3]
        force = p.hand_stiffness_n_m * (target - obs.tcp_pose[:3]) - p.hand_damping_ns_m * velocity
        if mode in ("touch", "slide"):
            force[2] = -p.touch_force_n
        elif mode == "press":
            felt_push = max(felt_push_n(obs), p.touch_force_n)  # the part on its entry pushes back
            force[2] = -min(felt_push + p.press_step_n, p.press_force_n)
        elif mode == "ease":
            force[2] = -eased_push_n(obs, p)
        elif mode == "hold":
            force = -p.hand_damping_ns_m * velocity
        if mode == "slide":  # along the search: just past sliding friction, tracking the sliding speed
            direction = self.slide_velocity / max(float(np.linalg.norm(self.slide_velocity)), 1e-9)
            axis = p.entry_search_axis
            force[axis] = p.slide_push_n * direction[axis] + p.slide_tracking_ns_m * (
                self.slide_velocity[axis] - velocity[axis]
            )
        norm = float(np.linalg.norm(force))
        if norm > p.max_hand_force_n:
            force *= p.max_hand_force_n / norm
        torque = self.hold_orientation(obs, p.wrist_stiffness_nm_rad, p.wrist_damping_nms_rad)
        return np.concatenate([force, torque]), gripper


class _VRPickPlace(_PickPlacePhases, ScriptedPoseOperator):
    def touch_depth_m(self) -> float:
        return self.params.vr_touch_depth_m

    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        p = self.params
        target, gripper, mode = self.plan(obs)
        tcp = obs.tcp_pose[:3]
        step = target - tcp
        norm = float(np.linalg.norm(step))
        if mode in ("spring", "touch") and norm > p.vr_max_step_m:
            # A hand moves the controller continuously.
            target = tcp + step * p.vr_max_step_m / norm
        if mode == "slide":
            axis = p.entry_search_axis
            target[axis] = tcp[axis] + np.sign(self.slide_velocity[axis]) * p.vr_slide_lead_m
        if mode in ("touch", "slide"):
            target[2] -= p.vr_touch_depth_m
        elif mode == "press":
            target[2] -= p.vr_press_depth_m
        elif mode == "ease":  # the spring's stretch for the eased push
            target[2] = tcp[2] - eased_push_n(obs, p) / p.vr_stiffness_n_m
        rotvec = unwrap_rotvec(matrix_to_rotvec(obs.goal["tool_rotation"]), obs.tcp_pose[3:])
        return np.concatenate([target, rotvec]), gripper


def _fuse_params() -> PickPlaceParams:
    # A firm 25 N push from the moment the fuse lands on the clip plate: the clip's 15 N is passed with a margin,
    # the same way every time (a push growing by 1 N a period snaps it just past 15 N, a peak that a policy
    # imitating it only slightly too softly never reaches). After the snap the push eases off 1 N a period, so
    # that the press lasts long enough to be learnt and the F/T reading shows when to let go
    # (docs/learning_every_task.md). The hand is as stiff as the peg's.
    return PickPlaceParams(press_step_n=25.0, ease_step_n=1.0, hand_stiffness_n_m=1000.0, hand_damping_ns_m=45.0)


class FuseClippingOperator(_BilateralPickPlace):
    """Bilateral: a firm 25 N push snaps the 15 N clip, then eases off 1 N a period."""

    default_params = staticmethod(_fuse_params)


def _vr_steadiness(params: PickPlaceParams) -> PickPlaceParams:
    # The soft follower under a push moves twice as far as the hand and faster (docs/learning_every_task.md).
    return replace(params, hover_tolerance_m=0.004, hover_speed_m_s=0.03)


class FuseClippingVROperator(_VRPickPlace):
    """VR: aim 5 cm below the clip plate (~25 N of impedance push), then ease the spring off 1 N a period."""

    default_params = staticmethod(lambda: _vr_steadiness(_fuse_params()))


def _fan_params() -> PickPlaceParams:
    # The slot leaves 0.5 mm a side along x, finer than the aim: slide across the rib until the prongs drop, then
    # push gently (the prongs only have to slide). The hand is as stiff as the peg's.
    return PickPlaceParams(
        press_force_n=6.0,
        vr_press_depth_m=0.012,
        entry_search=RasterSearchParams(speed_m_s=(0.004, 0.0)),
        hand_stiffness_n_m=1000.0,
        hand_damping_ns_m=45.0,
    )


class FanInsertionOperator(_BilateralPickPlace):
    default_params = staticmethod(_fan_params)


class FanInsertionVROperator(_VRPickPlace):
    default_params = staticmethod(lambda: _vr_steadiness(_fan_params()))

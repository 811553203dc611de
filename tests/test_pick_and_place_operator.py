"""The scripted pick-and-place people decide from what a camera policy observes: no timers, a push that grows from
what is felt and eases off after the snap, and a slide across a fit finer than their aim."""

import copy

import numpy as np
import pytest

from tests.operator_drive import drive_bilateral
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.sim.operators import make_operator, make_vr_operator
from wrench_act.sim.operators.base import OperatorInput
from wrench_act.sim.operators.pick_and_place import (
    PALM_ABOVE_TCP_M,
    FanInsertionOperator,
    FuseClippingOperator,
    FuseClippingVROperator,
    PickPlaceParams,
)


def _input(phase_goal: dict[str, np.ndarray], fz_felt_n: float = 0.0, gripper_pos: float = 0.0) -> OperatorInput:
    wrench = np.zeros(6)
    wrench[2] = fz_felt_n
    return OperatorInput(
        time_s=1.0,
        tcp_pose=np.array([0.45, 0.12, 0.1, np.pi, 0.0, 0.0]),
        tcp_twist=np.zeros(6),
        tcp_wrench=wrench,
        gripper_pos=gripper_pos,
        goal=phase_goal,
    )


@pytest.fixture
def goal() -> dict[str, np.ndarray]:
    return {
        "tool_rotation": np.diag([1.0, -1.0, -1.0]),
        "part_top": np.array([0.45, 0.12, 0.09]),
        "part_bottom": np.array([0.45, 0.12, 0.027]),
        "place": np.array([0.45, 0.12, 0.02]),
        "entry": np.array([0.45, 0.12, 0.026]),
        "done": np.array(False),
        "place_prior": np.array([0.45, 0.12, 0.02]),
        "place_in_wrist": np.array([0.0, -0.4, 0.1]),  # below the image centre, 0.1 m deep
    }


def _pushes_n(operator: FuseClippingOperator | FanInsertionOperator, goal, felt_n: tuple[float, ...]) -> list[float]:
    operator.phase = "press"
    return [-operator.act(_input(goal, fz_felt_n=-f, gripper_pos=0.67))[0][2] for f in felt_n]


def test_the_press_grows_one_step_beyond_the_felt_push_up_to_its_cap(goal) -> None:
    operator = FuseClippingOperator(seed=0, params=PickPlaceParams(press_force_n=25.0, press_step_n=1.0))
    p = operator.params
    expected = [p.touch_force_n + p.press_step_n, 5.0 + p.press_step_n, 10.0 + p.press_step_n, p.press_force_n]
    assert _pushes_n(operator, goal, (0.0, 5.0, 10.0, 40.0)) == pytest.approx(expected, abs=1e-9)


def test_the_fuse_expert_pushes_its_full_25_n_from_the_first_period_on_the_clip_plate(goal) -> None:
    """Past the clip's 15 N with a margin every time, not just past it at the end of a ramp."""
    assert _pushes_n(FuseClippingOperator(seed=0), goal, (0.0, 3.0, 16.0)) == pytest.approx([25.0] * 3, abs=1e-9)


@pytest.mark.parametrize("operator_class", [FuseClippingOperator, FuseClippingVROperator])
def test_after_the_snap_the_fuse_expert_eases_its_push_off_from_what_it_feels_then_opens(goal, operator_class) -> None:
    """The release follows the F/T reading, which counts the push down: a policy sees how far along it is."""
    operator = operator_class(seed=0)
    operator.phase = "press"
    snapped = dict(goal, done=np.array(True))
    tcp_z = 0.1
    pushes, grippers = [], []
    for felt_n in (25.0, 25.0, 18.0, 4.0, 2.5):
        action, gripper = operator.act(_input(snapped, fz_felt_n=-felt_n, gripper_pos=0.67))
        grippers.append(gripper)
        if operator_class is FuseClippingOperator:
            pushes.append(-action[2])
        else:  # the impedance spring's stretch below the tcp, as a push
            pushes.append((tcp_z - action[2]) * operator.params.vr_stiffness_n_m)
    # the snap seen while pressing; then one step below each felt push; below the 3 N touch it lets go
    assert operator.phase == "release"
    assert grippers == [1.0, 1.0, 1.0, 1.0, 1.0]
    step = operator.params.ease_step_n
    assert pushes[1:4] == pytest.approx([25.0 - step, 18.0 - step, 4.0 - step], abs=1e-9)
    assert operator.act(_input(snapped, fz_felt_n=-0.5, gripper_pos=0.67))[1] == 0.0


def test_the_fan_expert_presses_gently_growing_to_6_n(goal) -> None:
    assert _pushes_n(FanInsertionOperator(seed=0), goal, (0.0, 4.0, 20.0)) == pytest.approx([4.0, 5.0, 6.0], abs=1e-9)


def test_the_lift_waits_for_the_fingers_to_close_on_the_part_not_for_a_clock(goal) -> None:
    operator = FuseClippingOperator(seed=0)
    operator.phase = "grasp"
    late = _input(goal, gripper_pos=0.3)
    late.time_s = 100.0
    operator.act(late)
    assert operator.phase == "grasp"
    operator.act(_input(goal, gripper_pos=0.67))
    assert operator.phase == "lift"


@pytest.mark.parametrize("style", ["bilateral", "vr"])
def test_the_part_comes_down_as_it_closes_in_on_its_aim_without_waiting_to_be_aligned(goal, style: str) -> None:
    """The carried part's height is a continuous, rising function of its distance to the aim: no hover-then-drop."""
    operator = (make_operator if style == "bilateral" else make_vr_operator)("fuse_clipping", seed=0)
    operator.params.aim_noise_m = 0.0
    heights_m = []
    for off_aim_m in np.arange(0.0, 0.06, 0.0005):
        operator.reset()
        operator.phase = "place"
        carried = {**goal, "part_bottom": goal["part_bottom"] + np.array([off_aim_m, 0.0, 0.05])}
        obs = _input(carried, gripper_pos=0.67)
        obs.tcp_pose = obs.tcp_pose.copy()
        obs.tcp_pose[:3] = carried["part_bottom"] + np.array([0.0, 0.0, 0.085])
        obs.tcp_twist = np.array([-0.2, 0.0, 0.0, 0.0, 0.0, 0.0])  # still moving fast towards the aim
        target, _, _ = operator.plan(obs)
        heights_m.append(target[2] - 0.085)  # the part bottom's target height
    heights_m = np.array(heights_m)
    entry_m = goal["entry"][2]
    assert heights_m[0] < entry_m  # aimed into the entry, to touch it
    assert np.all(np.diff(heights_m) >= 0.0)
    p = operator.params
    steepest = p.funnel_slope + operator.touch_depth_m() / p.funnel_touch_ramp_m
    assert np.max(np.diff(heights_m)) <= steepest * 0.0005 + 1e-9  # no step anywhere
    assert heights_m[20] < heights_m[-1] - 0.005  # 10 mm off, already coming down from the carry height


@pytest.mark.parametrize("style", ["bilateral", "vr"])
def test_the_open_fingers_travel_at_the_carry_height_and_come_down_only_over_the_part(goal, style: str) -> None:
    """The approach's fingertip height is a continuous, rising function of the horizontal distance to the part: a
    hand that comes in at the part top's height 60 mm out, where it would knock the part over, is aimed at the carry
    height, and the fingers lower to their clearance above the part top only as they arrive over it."""
    operator = (make_operator if style == "bilateral" else make_vr_operator)("fan_insertion", seed=0)
    operator.params.aim_noise_m = 0.0
    top = goal["part_top"]
    heights_m = []
    for off_part_m in np.arange(0.0, 0.06, 0.0005):
        operator.reset()
        obs = _input(goal)
        obs.tcp_pose = obs.tcp_pose.copy()
        obs.tcp_pose[:3] = top + np.array([off_part_m, 0.0, 0.0])
        target, gripper, _ = operator.plan(obs)
        assert operator.phase == "approach" and gripper == 0.0
        heights_m.append(target[2] - top[2])
    heights_m = np.array(heights_m)
    p = operator.params
    assert heights_m[0] == pytest.approx(p.approach_clearance_m)
    assert np.all(np.diff(heights_m) >= 0.0)
    assert np.max(np.diff(heights_m)) <= p.funnel_slope * 0.0005 + 1e-9  # no step anywhere
    assert heights_m[-1] == pytest.approx(p.carry_height_m - top[2])


def _over_part(operator, goal, offset_m: np.ndarray, velocity_m_s: np.ndarray, phase: str, fz_n: float = 0.0) -> str:
    """The phase `operator` goes to from `phase` with its tcp at `offset_m` from where `phase` aims it (m, base
    frame), moving at `velocity_m_s`, feeling `fz_n` on the F/T sensor's z (N)."""
    operator.reset()
    operator.params.aim_noise_m = 0.0
    operator.phase = phase
    top = goal["part_top"]
    aimed = top + (np.array([0.0, 0.0, operator.params.approach_clearance_m]) if phase == "approach"
                   else np.array([0.0, 0.0, -PALM_ABOVE_TCP_M]))  # fmt: skip
    obs = _input(goal, fz_felt_n=fz_n)
    obs.tcp_pose = obs.tcp_pose.copy()
    obs.tcp_pose[:3] = aimed + offset_m
    obs.tcp_twist = np.array([*velocity_m_s, 0.0, 0.0, 0.0])
    operator.plan(obs)
    return operator.phase


@pytest.mark.parametrize("style", ["bilateral", "vr"])
def test_the_fingers_close_only_once_the_palm_rests_on_the_part(goal, style: str) -> None:
    """The palm on the part top, pressing 8 N: still coming down at 20 mm/s (the descent's impact), the fingers stay
    open; at rest (5 mm/s) they close. The same in both styles: touching, the part holds either follower."""
    operator = (make_operator if style == "bilateral" else make_vr_operator)("fan_insertion", seed=0)
    on_top = np.zeros(3)
    assert _over_part(operator, goal, on_top, np.array([0.0, 0.0, -0.02]), "descend", fz_n=-8.0) == "descend"
    assert _over_part(operator, goal, on_top, np.array([0.0, 0.0, -0.005]), "descend", fz_n=-8.0) == "grasp"
    assert _over_part(operator, goal, on_top, np.array([0.0, 0.0, -0.005]), "descend", fz_n=0.0) == "descend"


def test_the_vr_person_comes_down_from_the_hover_a_push_leaves_on_the_soft_follower(goal) -> None:
    """Over the part, 3 mm off the hover point and drifting at 20 mm/s, as a 2 N push leaves the 500 N/m pose
    follower: the VR person starts down; the bilateral person, whose 1000 N/m hand holds the follower twice as
    tightly, waits to be within 2 mm and 10 mm/s."""
    off, drift = np.array([0.003, 0.0, 0.0]), np.array([0.0, 0.02, 0.0])
    assert _over_part(make_vr_operator("fan_insertion", seed=0), goal, off, drift, "approach") == "descend"
    assert _over_part(make_operator("fan_insertion", seed=0), goal, off, drift, "approach") == "approach"
    steady = np.array([0.001, 0.0, 0.0]), np.array([0.0, 0.005, 0.0])
    assert _over_part(make_operator("fan_insertion", seed=0), goal, *steady, "approach") == "descend"


@pytest.mark.parametrize("task", ["fuse_clipping", "fan_insertion"])
def test_no_decision_reads_the_episode_clock(task: str) -> None:
    """Along a whole scripted episode, the same observation at another time gives the same action."""
    robot = UR5eFollower(
        UR5eFollowerConfig(task=task, seed=3, camera_height=16, camera_width=16, twin_id=f"clock-{task}")
    )
    robot.connect()
    robot.cameras = {}
    operator = make_operator(task, seed=3)
    operator.new_episode(3)
    twin = robot.arm.twin
    phases = set()
    try:
        for _ in range(900):
            s = robot.arm.read_state()
            obs = OperatorInput(twin.time_s, s.tcp_pose, s.tcp_twist, s.tcp_wrench, s.gripper_pos, twin.goal())
            twin_of_operator = copy.deepcopy(operator)
            wrench, gripper = operator.act(obs)
            shifted = copy.copy(obs)
            shifted.time_s = obs.time_s + 37.0
            assert twin_of_operator.act(shifted) == (pytest.approx(wrench), gripper)
            assert twin_of_operator.phase == operator.phase  # and the same decision for the next step
            phases.add(operator.phase)
            robot.arm.command_wrench(wrench, gripper)
            if twin.is_success():
                break
        assert twin.is_success()
    finally:
        robot.disconnect()
    assert {"grasp", "lift", "place", "release"} <= phases


@pytest.mark.parametrize("style", ["bilateral", "vr"])
def test_the_carry_heads_for_the_nominal_seat_until_the_wrist_camera_shows_the_seat(goal, style: str) -> None:
    """A policy sees one frame: while the seat is out of the wrist camera's 4:3 image, the person carries the part
    towards where the seat is in the nominal scene; once the image shows the seat, towards the seat itself."""
    operator = (make_operator if style == "bilateral" else make_vr_operator)("fuse_clipping", seed=0)
    operator.params.aim_noise_m = 0.0
    moved = {**goal, "place": goal["place"] + np.array([0.012, -0.008, 0.0])}  # the rail moved off its nominal place
    views = {
        "behind the carry, far left": (np.array([-2.5, 0.3, 0.18]), goal["place_prior"]),
        "past the image's top": (np.array([0.0, 0.95, 0.18]), goal["place_prior"]),
        "behind the camera": (np.array([0.0, 0.0, -0.05]), goal["place_prior"]),
        "wider than high, inside the 4:3 width": (np.array([-1.1, 0.05, 0.19]), moved["place"]),
        "below the centre": (np.array([0.0, -0.4, 0.1]), moved["place"]),
    }
    for where, (in_wrist, heading) in views.items():
        operator.reset()
        operator.phase = "place"
        obs = _input({**moved, "place_in_wrist": in_wrist}, gripper_pos=0.67)
        target, _, _ = operator.plan(obs)
        hand_offset = obs.tcp_pose[:3] - moved["part_bottom"]
        assert target[:2] == pytest.approx(heading[:2] + hand_offset[:2], abs=1e-9), where


def test_the_fan_person_slides_across_the_rib_until_the_prongs_drop_and_mounts_it() -> None:
    """Aimed 2 mm across the 0.5 mm a side fit, the prongs land on the rib's edge; the slide finds the slot."""

    def misaim(goal: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {**goal, "place": goal["place"] + np.array([0.002, 0.0, 0.0])}

    robot = drive_bilateral("fan_insertion", 2, 900, {"aim_noise_m": 0.0}, edit_goal=misaim)
    try:
        assert robot.arm.twin.is_success()
    finally:
        robot.disconnect()


def test_a_part_that_drops_into_its_fit_without_touching_the_entry_is_pushed_home(goal) -> None:
    """A stiff hand aimed well can carry the prongs straight into the slot: no contact is felt, and the part hangs
    part-way in unless the person then presses it home."""
    operator = FanInsertionOperator(seed=0)
    operator.reset()
    operator.phase = "place"
    dropped_in = {**goal, "part_bottom": goal["entry"] - np.array([0.0, 0.0, 0.003])}
    _, gripper = operator.act(_input(dropped_in, gripper_pos=0.67))
    assert operator.phase == "press"
    assert gripper == 1.0

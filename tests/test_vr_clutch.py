"""The VR controller-to-target mapping (`control/vr_clutch.py`) against the frames and motions it documents."""

import numpy as np
import pytest

from wrench_act.control.vr_clutch import (
    ClutchedPoseTarget,
    ControllerSample,
    VRPoseSettings,
    calibration_yaw,
    quaternion_xyzw_to_matrix,
)
from wrench_act.spatial import matrix_to_rotvec, rotvec_to_matrix

START = np.array([0.45, 0.0, 0.25, np.pi, 0.0, 0.0])  # TCP pose (m, rotation vector rad), tool pointing down
# WebXR local-floor axes: x right, y up, z back.
RIGHT, UP, BACK = np.eye(3)
DT = 0.02


def sample(position, clutch=True, rotation=None, scale=1.0, t=0.0) -> ControllerSample:
    rot = np.eye(3) if rotation is None else rotation
    return ControllerSample(np.asarray(position, float), rot, clutch, False, scale, t)


def drive(target: ClutchedPoseTarget, path, clutch=True, rotations=None, scale=1.0, t0=0.0) -> float:
    """Feed controller positions at 50 Hz; the time reached."""
    t = t0
    for i, p in enumerate(path):
        t += DT
        target.update(sample(p, clutch, None if rotations is None else rotations[i], scale, t), t)
    return t


def slow_line(start, end, steps: int = 50) -> list[np.ndarray]:
    return [start + (end - start) * (k / steps) for k in range(steps + 1)]


def make_target(yaw_rad: float = 0.0, **settings) -> ClutchedPoseTarget:
    target = ClutchedPoseTarget(VRPoseSettings(**settings), yaw_rad)
    target.reset(START)
    return target


def test_operator_forward_up_and_left_map_to_base_x_z_y_with_zero_yaw() -> None:
    origin = np.array([0.0, 1.2, 0.0])
    for xr_direction, base_direction in ((-BACK, [1, 0, 0]), (UP, [0, 0, 1]), (-RIGHT, [0, 1, 0])):
        target = make_target()
        drive(target, slow_line(origin, origin + 0.05 * xr_direction))
        np.testing.assert_allclose(target.pose()[:3] - START[:3], 0.05 * np.asarray(base_direction), atol=1e-9)


def test_calibration_motion_along_robot_x_defines_the_yaw() -> None:
    # The operator stands at the robot's side: moving along the robot's +x is moving to their right in XR.
    yaw = calibration_yaw(np.array([0.0, 1.0, 0.0]), np.array([0.15, 1.01, 0.0]), min_travel_m=0.1)
    target = make_target(yaw)
    origin = np.array([0.3, 1.0, -0.2])
    drive(target, slow_line(origin, origin + 0.04 * RIGHT))
    np.testing.assert_allclose(target.pose()[:3] - START[:3], [0.04, 0.0, 0.0], atol=1e-6)
    target = make_target(yaw)  # and the operator's forward is then the robot's +y
    drive(target, slow_line(origin, origin - 0.04 * BACK))
    np.testing.assert_allclose(target.pose()[:3] - START[:3], [0.0, 0.04, 0.0], atol=1e-6)


@pytest.mark.parametrize(
    "end, complaint", [([0.05, 1.0, 0.0], "at least 10 cm"), ([0.11, 1.3, 0.0], "vertical")]
)
def test_calibration_refuses_a_short_or_vertical_motion(end, complaint) -> None:
    with pytest.raises(ValueError, match=complaint):
        calibration_yaw(np.array([0.0, 1.0, 0.0]), np.array(end), min_travel_m=0.1)


def test_released_clutch_holds_the_target_and_engaging_again_moves_relative_to_it() -> None:
    target = make_target()
    a = np.array([0.0, 1.0, 0.0])
    t = drive(target, slow_line(a, a - 0.03 * BACK))  # 3 cm forward
    held = target.pose()
    t = drive(target, slow_line(a - 0.03 * BACK, a + 0.30 * BACK), clutch=False, t0=t)  # hand goes back 33 cm
    np.testing.assert_allclose(target.pose(), held, atol=1e-12)
    b = a + 0.30 * BACK
    drive(target, slow_line(b, b - 0.02 * BACK), t0=t)  # re-grip there, 2 cm forward
    np.testing.assert_allclose(target.pose()[:3] - START[:3], [0.05, 0.0, 0.0], atol=1e-9)


def test_motion_scale_and_the_page_scale_multiply_the_displacement() -> None:
    target = make_target(motion_scale=0.5)
    a = np.array([0.0, 1.0, 0.0])
    drive(target, slow_line(a, a + 0.08 * UP), scale=0.5)
    np.testing.assert_allclose(target.pose()[:3] - START[:3], [0.0, 0.0, 0.02], atol=1e-9)


def test_turning_the_controller_about_up_turns_the_target_about_base_z() -> None:
    target = make_target(rotation_scale=1.0)
    angles = np.linspace(0.0, 0.3, 31)
    rotations = [rotvec_to_matrix(UP * a) for a in angles]
    drive(target, [np.array([0.0, 1.0, 0.0])] * len(angles), rotations=rotations)
    turned = rotvec_to_matrix(target.pose()[3:]) @ rotvec_to_matrix(START[3:]).T
    np.testing.assert_allclose(matrix_to_rotvec(turned), [0.0, 0.0, 0.3], atol=1e-9)


def test_target_is_clamped_to_the_workspace_box() -> None:
    target = make_target(workspace_max_m=(0.5, 0.35, 0.55))
    a = np.array([0.0, 1.0, 0.0])
    drive(target, slow_line(a, a - 0.3 * BACK, steps=200))  # 30 cm forward, slowly
    np.testing.assert_allclose(target.pose()[:3], [0.5, 0.0, 0.25], atol=1e-9)


def test_a_fast_swing_is_followed_at_the_speed_limit() -> None:
    target = make_target(max_speed_m_s=0.25)
    a = np.array([0.0, 1.0, 0.0])
    path = slow_line(a, a - 0.04 * BACK, steps=4)  # 4 cm in 80 ms: 0.5 m/s, under the 5 cm jump limit per sample
    t = drive(target, path)
    steps = [target.pose()[0] - START[0]]
    for _ in range(20):
        t += DT
        target.update(sample(path[-1], t=t), t)
        steps.append(target.pose()[0] - START[0])
    assert steps[0] == pytest.approx(0.25 * 4 * DT)  # the first sample has no elapsed time to move in
    assert np.all(np.diff(steps) <= 0.25 * DT + 1e-12)
    assert steps[-1] == pytest.approx(0.04)


def test_a_tracking_glitch_re_engages_instead_of_jumping() -> None:
    target = make_target()
    a = np.array([0.0, 1.0, 0.0])
    t = drive(target, slow_line(a, a - 0.02 * BACK))
    before = target.pose()
    glitch = a - 0.02 * BACK + 0.4 * RIGHT  # 40 cm between two samples
    t = drive(target, [glitch], t0=t)
    np.testing.assert_allclose(target.pose(), before, atol=1e-12)
    drive(target, slow_line(glitch, glitch + 0.01 * UP), t0=t)
    np.testing.assert_allclose(target.pose()[:3] - before[:3], [0.0, 0.0, 0.01], atol=1e-9)


def test_quaternion_xyzw_matches_the_rotation_vector() -> None:
    axis_angle = np.array([0.1, -0.4, 0.25])
    angle = np.linalg.norm(axis_angle)
    q = np.concatenate([np.sin(angle / 2) * axis_angle / angle, [np.cos(angle / 2)]])
    np.testing.assert_allclose(quaternion_xyzw_to_matrix(q), rotvec_to_matrix(axis_angle), atol=1e-12)

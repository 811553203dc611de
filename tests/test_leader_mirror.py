"""The leader's servo target: it follows the follower within its speed limits and re-aligns slowly after a jump."""

import numpy as np
import pytest

from wrench_act.control.leader_mirror import (
    MirrorJumpError,
    MirrorLimits,
    MirrorTarget,
    follower_pose_in_leader_base,
    follower_twist_in_leader_base,
    lead_by_lookahead,
)
from wrench_act.spatial import rotvec_to_matrix

LIMITS = MirrorLimits(0.25, 1.0, 0.005, 0.05, 0.05, 0.2, 0.25, 1.0)
DT_S = 0.002
START = np.array([0.45, 0.0, 0.15, np.pi, 0.0, 0.0])


def _run(target: MirrorTarget, goal: np.ndarray, seconds: float) -> tuple[list[np.ndarray], list[bool]]:
    poses, aligned = [], []
    for _ in range(round(seconds / DT_S)):
        poses.append(target.step(goal, DT_S))
        aligned.append(target.aligned)
    return poses, aligned


def test_a_follower_moving_at_its_speed_limit_stays_aligned_and_tracked() -> None:
    target = MirrorTarget(START, LIMITS)
    for k in range(500):  # 1 s at 0.1 m/s, force mode's default speed limit
        goal = START + np.array([0.1 * k * DT_S, 0, 0, 0, 0, 0])
        pose = target.step(goal, DT_S)
        assert target.aligned
    assert np.linalg.norm(pose[:3] - goal[:3]) < 1e-9


def test_a_5_cm_jump_is_re_aligned_at_the_approach_speed_then_tracked_again() -> None:
    target = MirrorTarget(START, LIMITS)
    _run(target, START, 0.01)
    jumped = START + np.array([0.05, 0, 0, 0, 0, 0])
    poses, aligned = _run(target, jumped, 1.2)
    speeds = np.linalg.norm(np.diff([p[:3] for p in poses], axis=0), axis=1) / DT_S
    assert not aligned[0] and speeds.max() <= LIMITS.realign_speed_m_s + 1e-9
    assert aligned[-1] and np.linalg.norm(poses[-1][:3] - jumped[:3]) < 1e-3
    assert sum(not a for a in aligned) * DT_S == pytest.approx(0.05 / LIMITS.realign_speed_m_s, abs=0.02)


def test_a_jump_beyond_the_re_align_limit_is_a_fault() -> None:
    target = MirrorTarget(START, LIMITS)
    with pytest.raises(MirrorJumpError, match="re-aligned"):
        target.step(START + np.array([0.3, 0, 0, 0, 0, 0]), DT_S)


def test_mirrored_pose_uses_the_inverse_of_the_wrench_mapping() -> None:
    """With the leader's base turned 90 deg about z from the follower's, the mirrored pose mapped forward by the
    wrench's rotation is the follower's pose again: motion and wrench share one mapping, no active loop."""
    rotvec = np.array([0.0, 0.0, np.pi / 2])  # leader-base vectors -> follower base
    follower = np.array([0.4, 0.0, 0.2, np.pi, 0.0, 0.0])
    leader = follower_pose_in_leader_base(follower, rotvec_to_matrix(rotvec))
    r = rotvec_to_matrix(rotvec)
    np.testing.assert_allclose(r @ leader[:3], follower[:3], atol=1e-12)
    np.testing.assert_allclose(r @ rotvec_to_matrix(leader[3:]), rotvec_to_matrix(follower[3:]), atol=1e-12)


def test_the_servo_target_leads_by_where_the_follower_will_be_a_lookahead_ahead() -> None:
    """A follower moving at 0.1 m/s along x and turning at 0.5 rad/s about the base z axis is, 0.1 s later, 10 mm
    further along x and turned 0.05 rad about base z: the led target is that pose."""
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.5])
    led = lead_by_lookahead(START, twist, 0.1)
    np.testing.assert_allclose(led[:3], START[:3] + [0.01, 0.0, 0.0], atol=1e-12)
    turned = rotvec_to_matrix(np.array([0.0, 0.0, 0.05])) @ rotvec_to_matrix(START[3:])
    np.testing.assert_allclose(rotvec_to_matrix(led[3:]), turned, atol=1e-12)


def test_the_followers_twist_is_mapped_into_the_leader_base_like_its_pose() -> None:
    """With the leader's base turned 90 deg about z, a follower moving along its +y moves along the leader's +x."""
    r = rotvec_to_matrix(np.array([0.0, 0.0, np.pi / 2]))
    twist = follower_twist_in_leader_base(np.array([0.0, 0.2, 0.0, 0.0, 0.3, 0.0]), r)
    np.testing.assert_allclose(twist, [0.2, 0.0, 0.0, 0.3, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("step_s", [0.001, 0.5], ids=["shorter_than_a_period", "longer_than_the_dead_man"])
def test_a_mirror_step_cap_outside_one_period_to_the_dead_man_is_refused(step_s: float) -> None:
    from wrench_act.drivers.config_ur_rtde import LeaderSettings

    with pytest.raises(ValueError, match="mirror_max_step_s"):
        LeaderSettings(mirror_max_step_s=step_s)

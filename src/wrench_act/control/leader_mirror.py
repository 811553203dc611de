"""The leader's mirroring law: which pose the leader's servoL chases, how fast, and what counts as a jump.

The follower's TCP pose (follower base frame) is mapped into the leader's base frame with the inverse of the
rotation that maps the leader's handle wrench into the follower's frame, so wrench and motion share one mapping and
the pair forms no active loop. The servo target then moves toward that pose at bounded speed; a follower pose
that jumps away is re-aligned slowly, and one too far to re-align is a fault.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.spatial import clip_norm, matrix_to_rotvec, rotation_error, rotvec_to_matrix


def follower_pose_in_leader_base(follower_pose: np.ndarray, r_follower_leader: np.ndarray) -> np.ndarray:
    """(6,) the follower's TCP pose (m, rad; follower base frame) expressed in the leader's base frame.

    `r_follower_leader` (3, 3) rotates leader-base vectors into the follower's base (the rotation of
    `leader_to_follower_rotvec`, as in the handle wrench's mapping); its inverse brings the follower's pose back.
    """
    r = np.asarray(r_follower_leader, dtype=float)
    pose = np.asarray(follower_pose, dtype=float)
    return np.concatenate([r.T @ pose[:3], matrix_to_rotvec(r.T @ rotvec_to_matrix(pose[3:]))])


def follower_twist_in_leader_base(follower_twist: np.ndarray, r_follower_leader: np.ndarray) -> np.ndarray:
    """(6,) the follower's TCP twist (m/s, rad/s; follower base frame) expressed in the leader's base frame."""
    r = np.asarray(r_follower_leader, dtype=float)
    twist = np.asarray(follower_twist, dtype=float)
    return np.concatenate([r.T @ twist[:3], r.T @ twist[3:]])


def lead_by_lookahead(target_pose: np.ndarray, twist: np.ndarray, lookahead_s: float) -> np.ndarray:
    """(6,) the servo target `target_pose` (m, rad) moved ahead by `lookahead_s` (s) along `twist` (6,) (m/s,
    rad/s; the same frame).

    servoj accelerates toward `gain * (target - (pose + lookahead * velocity))`: chasing a pose alone, it trails a
    moving pose by the lookahead. Leading the target by the same lookahead along the followed pose's velocity
    makes it track position and velocity both, which removes that lag from the bilateral loop.
    """
    target, lead = np.asarray(target_pose, dtype=float), lookahead_s * np.asarray(twist, dtype=float)
    rotation = rotvec_to_matrix(lead[3:]) @ rotvec_to_matrix(target[3:])
    return np.concatenate([target[:3] + lead[:3], matrix_to_rotvec(rotation)])


# The re-aligning target has arrived on the follower's pose within these (m, rad).
ARRIVED_M, ARRIVED_RAD = 1e-6, 1e-5


class MirrorJumpError(ValueError):
    """The follower's pose is further from the leader than re-aligning may bridge."""


@dataclass
class MirrorLimits:
    """How the servo target may move (m/s, rad/s), what counts as a jump (m, rad), and the largest jump that is
    re-aligned rather than a fault (m, rad)."""

    max_speed_m_s: float
    max_speed_rad_s: float
    max_jump_m: float
    max_jump_rad: float
    realign_speed_m_s: float
    realign_speed_rad_s: float
    max_realign_m: float
    max_realign_rad: float


class MirrorTarget:
    """The leader's servo target: it starts at the leader's pose and chases the mirrored follower pose.

    While aligned, the target follows the follower's pose at up to the mirroring speeds; a follower moving at its
    force-mode speed limits stays aligned. When the follower's pose is more than a jump away from the target (a
    reconnect, a new TCP, a scene reset on the twin), the target re-aligns at the slow approach speeds and
    `aligned` is False until it arrives: the operator's wrench must not pass meanwhile.
    """

    def __init__(self, start_pose: np.ndarray, limits: MirrorLimits) -> None:
        start = np.asarray(start_pose, dtype=float)
        self.limits = limits
        self.position = start[:3].copy()
        self.rotation = rotvec_to_matrix(start[3:])
        self.aligned = False  # until the first step finds the follower within a jump

    def _distance(self, goal_position: np.ndarray, goal_rotation: np.ndarray) -> tuple[float, float]:
        return (
            float(np.linalg.norm(goal_position - self.position)),
            float(np.linalg.norm(rotation_error(goal_rotation, self.rotation))),
        )

    def step(self, goal_pose: np.ndarray, dt_s: float) -> np.ndarray:
        """Move toward `goal_pose` (6,) (m, rad; leader base frame) for `dt_s` seconds; the new target pose (6,).
        Raises `MirrorJumpError` when the goal is further than re-aligning may bridge."""
        goal = np.asarray(goal_pose, dtype=float)
        goal_rotation = rotvec_to_matrix(goal[3:])
        lim = self.limits
        far_m, far_rad = self._distance(goal[:3], goal_rotation)
        if far_m > lim.max_realign_m or far_rad > lim.max_realign_rad:
            raise MirrorJumpError(
                f"the follower's pose is {far_m * 1e3:.0f} mm / {far_rad:.2f} rad from the leader's target (at most "
                f"{lim.max_realign_m * 1e3:.0f} mm / {lim.max_realign_rad:.2f} rad are re-aligned)"
            )
        if far_m > lim.max_jump_m or far_rad > lim.max_jump_rad:
            self.aligned = False
        speed_m_s, speed_rad_s = (
            (lim.max_speed_m_s, lim.max_speed_rad_s)
            if self.aligned
            else (lim.realign_speed_m_s, lim.realign_speed_rad_s)
        )
        self.position = self.position + clip_norm(goal[:3] - self.position, speed_m_s * dt_s)
        turn = clip_norm(rotation_error(goal_rotation, self.rotation), speed_rad_s * dt_s)
        self.rotation = rotvec_to_matrix(turn) @ self.rotation
        if not self.aligned:  # aligned again once a slow step reaches the goal, so the last step is slow too
            left_m, left_rad = self._distance(goal[:3], goal_rotation)
            self.aligned = left_m <= ARRIVED_M and left_rad <= ARRIVED_RAD
        return np.concatenate([self.position, matrix_to_rotvec(self.rotation)])

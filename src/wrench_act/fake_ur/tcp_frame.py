"""The fake controller's TCP: the point its poses, twists and position targets refer to, set by `setTcp`.

The twin's physics has one tool point, the model's TCP. A controller reports and commands at whatever TCP it was
given, so a new offset moves the reported pose (a pose jump for a client already following it). `TcpShift` is the
transform from the model's TCP to the set one, constant in the tool frame: `d_p` (m, model TCP frame) and `r_d`.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.spatial import cross3, matrix_to_rotvec, rotvec_to_matrix


def _pose_matrix(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pose = np.asarray(pose, dtype=float)
    return pose[:3], rotvec_to_matrix(pose[3:])


@dataclass(frozen=True)
class TcpShift:
    """The set TCP in the model TCP's frame."""

    d_p: np.ndarray
    r_d: np.ndarray

    @classmethod
    def between(cls, model_offset: np.ndarray, set_offset: np.ndarray) -> "TcpShift":
        """From the model's TCP and the set TCP, both in the flange frame (6,) (m, rotation vector rad)."""
        p_m, r_m = _pose_matrix(model_offset)
        p_s, r_s = _pose_matrix(set_offset)
        return cls(r_m.T @ (p_s - p_m), r_m.T @ r_s)

    def reported_pose(self, model_pose: np.ndarray) -> np.ndarray:
        """(6,) the set TCP's pose (base frame) from the model TCP's."""
        p, r = _pose_matrix(model_pose)
        return np.concatenate([p + r @ self.d_p, matrix_to_rotvec(r @ self.r_d)])

    def reported_twist(self, model_twist: np.ndarray, model_rotation: np.ndarray) -> np.ndarray:
        """(6,) the set TCP's twist (m/s, rad/s, base frame) from the model TCP's."""
        twist = np.asarray(model_twist, dtype=float)
        return np.concatenate([twist[:3] + cross3(twist[3:], model_rotation @ self.d_p), twist[3:]])

    def model_pose(self, reported_pose: np.ndarray) -> np.ndarray:
        """(6,) the model TCP's pose that puts the set TCP at `reported_pose` (a position target)."""
        p, r = _pose_matrix(reported_pose)
        r_m = r @ self.r_d.T
        return np.concatenate([p - r_m @ self.d_p, matrix_to_rotvec(r_m)])

    def model_twist(self, reported_twist: np.ndarray, model_rotation: np.ndarray) -> np.ndarray:
        """(6,) the model TCP's twist that moves the set TCP at `reported_twist` (a speedl target)."""
        twist = np.asarray(reported_twist, dtype=float)
        return np.concatenate([twist[:3] - cross3(twist[3:], model_rotation @ self.d_p), twist[3:]])

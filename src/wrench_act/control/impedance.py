"""The Cartesian impedance model: w = Kp (x_des - x) + Kd (xdot_des - xdot) (Hechtl et al., Eq. 1 and Sec. IV-B).

It executes pose actions on top of force mode (the VR-style baseline) and converts datasets between the pose and
wrench action spaces. Frames: base frame at the TCP. Poses are (x, y, z, rx, ry, rz) in m and rotation vectors
(rad); the orientation error is the rotation vector of R_des R^T. Units: Kp N/m and Nm/rad, Kd Ns/m and Nms/rad.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.spatial import rotation_error, rotvec_to_matrix


@dataclass
class ImpedanceGains:
    """Diagonal stiffness and damping. Stiffness as low as tracking allows: with force mode's own admittance
    damping (~50 Ns/m here) the free-space tracking time constant is (Kd + 50) / Kp, about 0.14 s."""

    kp_linear_n_m: tuple[float, float, float] = (500.0, 500.0, 500.0)
    kp_angular_nm_rad: tuple[float, float, float] = (15.0, 15.0, 15.0)
    kd_linear_ns_m: tuple[float, float, float] = (20.0, 20.0, 20.0)
    kd_angular_nms_rad: tuple[float, float, float] = (0.5, 0.5, 0.5)

    def __post_init__(self) -> None:
        for name in ("kp_linear_n_m", "kp_angular_nm_rad", "kd_linear_ns_m", "kd_angular_nms_rad"):
            values = getattr(self, name)
            if len(values) != 3 or min(values) < 0.0:
                raise ValueError(f"ImpedanceGains.{name} needs 3 non-negative values, got {values}")
        if min(self.kp_linear_n_m + self.kp_angular_nm_rad) <= 0.0:
            raise ValueError("impedance stiffness must be positive on every axis (it is inverted for conversion)")

    @property
    def kp(self) -> np.ndarray:
        return np.concatenate([self.kp_linear_n_m, self.kp_angular_nm_rad])

    @property
    def kd(self) -> np.ndarray:
        return np.concatenate([self.kd_linear_ns_m, self.kd_angular_nms_rad])


def pose_error(pose_des: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(6,) error x_des - x: position difference (m) and orientation error rotation vector (rad), base frame."""
    rot_err = rotation_error(rotvec_to_matrix(pose_des[3:]), rotvec_to_matrix(pose[3:]))
    return np.concatenate([pose_des[:3] - pose[:3], rot_err])


def apply_pose_error(pose: np.ndarray, error: np.ndarray) -> np.ndarray:
    """The pose x_des with pose_error(x_des, pose) == error: inverse of `pose_error` (base frame)."""
    rot_des = rotvec_to_matrix(error[3:]) @ rotvec_to_matrix(pose[3:])
    from wrench_act.spatial import matrix_to_rotvec, unwrap_rotvec

    return np.concatenate([pose[:3] + error[:3], unwrap_rotvec(matrix_to_rotvec(rot_des), pose[3:])])


def impedance_wrench(
    pose_des: np.ndarray, pose: np.ndarray, twist_des: np.ndarray, twist: np.ndarray, gains: ImpedanceGains
) -> np.ndarray:
    """w = Kp (x_des - x) + Kd (xdot_des - xdot), (6,) N and Nm."""
    return gains.kp * pose_error(pose_des, pose) + gains.kd * (twist_des - twist)

"""The paper's execution law for a wrench policy: w_cmd = w_pred - Kd * xdot (Hechtl et al., Sec. III-D).

Frames: base frame at the TCP. Units: wrench N / Nm, twist m/s / rad/s, damping Ns/m / Nms/rad.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class WrenchLawGains:
    """Velocity damping added to the predicted wrench; a fixed stabilising term, not learned."""

    # Translational damping Kd (Ns/m) for x, y, z.
    kd_linear_ns_m: tuple[float, float, float] = (20.0, 20.0, 20.0)
    # Rotational damping Kd (Nms/rad) for rx, ry, rz.
    kd_angular_nms_rad: tuple[float, float, float] = (0.5, 0.5, 0.5)

    def as_vector(self) -> np.ndarray:
        """The diagonal of Kd as a (6,) array."""
        return np.concatenate([self.kd_linear_ns_m, self.kd_angular_nms_rad])


def damped_wrench(predicted_wrench: np.ndarray, tcp_twist: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """w_cmd = w_pred - Kd * xdot, with diagonal Kd (6,). All (6,) arrays, base frame at the TCP."""
    return predicted_wrench - kd * tcp_twist

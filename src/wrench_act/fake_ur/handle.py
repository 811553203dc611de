"""The leader fake's handle and its Axia80, as physics sees them: what the sensor reads beyond the hand's wrench.

The real sensor reads the hand's load plus the handle's weight (mass and centre of mass fixed to the sensor) plus
its own zero offset, with noise. Nothing here knows the driver's compensation: the fake's gravity is the twin
model's, and its offsets are its own, so a driver that forgets the handle's weight or tares at the wrong time
moves the follower here as it would on the real pair.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.spatial import cross3


@dataclass
class HandleModel:
    """The handle on the leader's sensor and the sensor's own errors (sensor frame; kg, m, N, Nm)."""

    mass_kg: float = 0.4
    com_in_sensor_m: tuple[float, float, float] = (0.0, 0.01, 0.05)
    # The sensor's zero offset before any bias is taken (N, Nm).
    sensor_offset: tuple[float, float, float, float, float, float] = (1.5, -0.8, 3.0, 0.05, -0.04, 0.02)
    # Standard deviation of each sample's noise per axis (N, Nm).
    noise_force_n: float = 0.02
    noise_torque_nm: float = 0.001

    def __post_init__(self) -> None:
        if self.mass_kg < 0.0 or min(self.noise_force_n, self.noise_torque_nm) < 0.0:
            raise ValueError("the handle's mass and the sensor's noise must be non-negative")


@dataclass
class HandGrip:
    """A hand holding the handle (`fake grip`): a spring-damper between the hand and the handle's grip point, the
    leader's TCP. A relaxed human grip is about 300-1,000 N/m with some 5-20 N s/m of damping."""

    stiffness_n_m: float = 1000.0
    damping_ns_m: float = 10.0

    def __post_init__(self) -> None:
        if self.stiffness_n_m <= 0.0 or self.damping_ns_m < 0.0:
            raise ValueError("a grip needs a positive stiffness and a non-negative damping")

    def force(
        self, hand_position_m: np.ndarray, tcp_position_m: np.ndarray, tcp_velocity_m_s: np.ndarray
    ) -> np.ndarray:
        """(3,) the force the hand, held still at `hand_position_m`, applies to the handle (N, base frame)."""
        return self.stiffness_n_m * (hand_position_m - tcp_position_m) - self.damping_ns_m * tcp_velocity_m_s


def sensor_reading(
    model: HandleModel,
    hand_in_sensor: np.ndarray,
    r_base_sensor: np.ndarray,
    gravity_base_m_s2: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """(6,) what the sensor reads (N, Nm; sensor frame, about its origin): the hand's load (6,), the handle's
    weight at the sensor's rotation `r_base_sensor` (sensor -> base), the sensor's offset and noise."""
    weight = model.mass_kg * (np.asarray(r_base_sensor).T @ np.asarray(gravity_base_m_s2, dtype=float))
    load = np.concatenate([weight, cross3(np.asarray(model.com_in_sensor_m), weight)])
    sigma = np.array([model.noise_force_n] * 3 + [model.noise_torque_nm] * 3)
    return (
        np.asarray(hand_in_sensor, dtype=float)
        + load
        + np.asarray(model.sensor_offset)
        + sigma * rng.standard_normal(6)
    )

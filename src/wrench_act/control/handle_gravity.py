"""The leader handle's weight on its F/T sensor: the model, its least-squares identification, its compensation.

A handle of mass m (kg) whose centre of mass sits at c (m, sensor frame) loads the sensor with its weight. With the
sensor's rotation R (sensor frame -> robot base frame) and gravity g (m/s^2, base frame), the sensor reads, in its
own frame and about its origin:

    force  = b_f + m R^T g
    torque = b_t + c x (m R^T g)

where b_f (N) and b_t (Nm) are the sensor's bias. Both lines are linear in the unknowns: (b_f, m) for the force and
(b_t, m c) for the torque, so readings at rest in a few orientations whose gravity directions span the sensor frame
identify them by linear least squares. The operator's wrench is the reading minus the bias and the handle's weight.
"""

from dataclasses import dataclass

import numpy as np

from wrench_act.arm.interface import HandleCalibration
from wrench_act.spatial import cross3, rotvec_to_matrix, skew

# Below this ratio of the smallest to the largest singular value the orientations do not identify the model.
MIN_SINGULAR_VALUE_RATIO = 1e-3


def handle_weight_in_sensor(
    calibration: HandleCalibration, r_base_sensor: np.ndarray, gravity_base_m_s2: np.ndarray
) -> np.ndarray:
    """(6,) the load the handle's weight puts on the sensor (N, Nm; sensor frame, about its origin), bias excluded."""
    weight = calibration.mass_kg * (np.asarray(r_base_sensor).T @ np.asarray(gravity_base_m_s2, dtype=float))
    return np.concatenate([weight, cross3(np.asarray(calibration.com_in_sensor_m), weight)])


def operator_wrench_in_sensor(
    raw_wrench: np.ndarray,
    calibration: HandleCalibration,
    r_base_sensor: np.ndarray,
    gravity_base_m_s2: np.ndarray,
) -> np.ndarray:
    """(6,) what the hand applies to the handle (N, Nm; sensor frame, about its origin) from a raw reading (6,)."""
    return (
        np.asarray(raw_wrench, dtype=float)
        - calibration.bias()
        - handle_weight_in_sensor(calibration, r_base_sensor, gravity_base_m_s2)
    )


def rebias_at_rest(
    calibration: HandleCalibration,
    raw_wrench_at_rest: np.ndarray,
    r_base_sensor: np.ndarray,
    gravity_base_m_s2: np.ndarray,
) -> HandleCalibration:
    """The calibration with the sensor's bias re-estimated from one untouched reading (6,) at a known orientation."""
    weight = handle_weight_in_sensor(calibration, r_base_sensor, gravity_base_m_s2)
    return calibration.with_bias(np.asarray(raw_wrench_at_rest, dtype=float) - weight)


@dataclass(frozen=True)
class GravityLoadFit:
    """A least-squares fit of a load's weight on an F/T sensor: mass (kg), first moment m c (kg m, sensor frame),
    the sensor's bias (N, Nm) and the RMS residual over the readings (N, Nm)."""

    mass_kg: float
    first_moment_kg_m: np.ndarray
    force_bias_n: np.ndarray
    torque_bias_nm: np.ndarray
    residual_force_n: float
    residual_torque_nm: float
    poses: int


def fit_gravity_load(
    raw_wrenches: np.ndarray, r_base_sensors: np.ndarray, gravity_base_m_s2: np.ndarray
) -> GravityLoadFit:
    """Least-squares mass, first moment and sensor bias from untouched readings.

    raw_wrenches: (n, 6) mean readings at rest (N, Nm, sensor frame); r_base_sensors: (n, 3, 3) the sensor's rotation
    at each. Raises `ValueError` when the orientations do not identify the model (fewer than three gravity
    directions, or all in one plane through the sensor's origin).
    """
    raw = np.asarray(raw_wrenches, dtype=float)
    rotations = np.asarray(r_base_sensors, dtype=float)
    g = np.asarray(gravity_base_m_s2, dtype=float)
    n = len(raw)
    if n < 3 or raw.shape != (n, 6) or rotations.shape != (n, 3, 3):
        raise ValueError(f"a gravity-load fit needs >= 3 readings (n, 6) and rotations (n, 3, 3), got {raw.shape}")
    g_sensor = np.einsum("nji,j->ni", rotations, g)  # R^T g per pose
    # force = b_f + m g_s: unknowns (b_f, m)
    a_force = np.zeros((3 * n, 4))
    a_torque = np.zeros((3 * n, 6))
    for i, gs in enumerate(g_sensor):
        a_force[3 * i : 3 * i + 3, :3] = np.eye(3)
        a_force[3 * i : 3 * i + 3, 3] = gs
        # torque = b_t + p x g_s = b_t - [g_s]x p, with p = m c: unknowns (b_t, p)
        a_torque[3 * i : 3 * i + 3, :3] = np.eye(3)
        a_torque[3 * i : 3 * i + 3, 3:] = -skew(gs)
    for name, a in (("force", a_force), ("torque", a_torque)):
        singular = np.linalg.svd(a, compute_uv=False)
        if singular[-1] < MIN_SINGULAR_VALUE_RATIO * singular[0]:
            raise ValueError(f"the calibration orientations do not identify the load's {name} model")
    x_force, *_ = np.linalg.lstsq(a_force, raw[:, :3].reshape(-1), rcond=None)
    x_torque, *_ = np.linalg.lstsq(a_torque, raw[:, 3:].reshape(-1), rcond=None)
    res_f = a_force @ x_force - raw[:, :3].reshape(-1)
    res_t = a_torque @ x_torque - raw[:, 3:].reshape(-1)
    return GravityLoadFit(
        mass_kg=float(x_force[3]),
        first_moment_kg_m=x_torque[3:],
        force_bias_n=x_force[:3],
        torque_bias_nm=x_torque[:3],
        residual_force_n=float(np.sqrt(np.mean(res_f**2))),
        residual_torque_nm=float(np.sqrt(np.mean(res_t**2))),
        poses=n,
    )


def fit_handle(
    raw_wrenches: np.ndarray, r_base_sensors: np.ndarray, gravity_base_m_s2: np.ndarray
) -> HandleCalibration:
    """The handle's mass, centre of mass and the sensor's bias from untouched readings (see `fit_gravity_load`)."""
    fit = fit_gravity_load(raw_wrenches, r_base_sensors, gravity_base_m_s2)
    com = fit.first_moment_kg_m / fit.mass_kg if abs(fit.mass_kg) > 1e-6 else np.zeros(3)
    return HandleCalibration(
        mass_kg=fit.mass_kg,
        com_in_sensor_m=tuple(float(v) for v in com),
        force_bias_n=tuple(float(v) for v in fit.force_bias_n),
        torque_bias_nm=tuple(float(v) for v in fit.torque_bias_nm),
        residual_force_n=fit.residual_force_n,
        residual_torque_nm=fit.residual_torque_nm,
        poses=fit.poses,
    )


def calibration_orientations(r_base_tcp: np.ndarray, tilt_rad: float) -> list[np.ndarray]:
    """TCP rotations for the calibration (base frame): the start, and tilted by +-tilt about the base x and y axes
    through the TCP, in the order that keeps each move short. Five gravity directions in the sensor frame, not
    coplanar for any tilt in (0, pi/2)."""
    x, y = np.eye(3)[0], np.eye(3)[1]
    tilts = [np.zeros(3), tilt_rad * x, tilt_rad * y, -tilt_rad * x, -tilt_rad * y]
    return [rotvec_to_matrix(t) @ r_base_tcp for t in tilts]

"""What a follower's payload setting leaves unmodelled, from F/T readings at rest in a few tool orientations.

The controller subtracts the weight of the payload it was told (mass m_set, centre of gravity c_set in the flange
frame) from its sensor and reports the rest, zeroed at the last `zeroFtSensor`. A tool of mass m and centre c then
reads at rest, in the flange frame and about the flange origin, with R the flange's rotation (flange -> base) and g
gravity (base frame):

    force  = b_f + (m - m_set) R^T g
    torque = b_t + (m c - m_set c_set) x (R^T g)

where b is whatever the last zeroing absorbed. This is the handle model of `control/handle_gravity.py` with the
mass error for the mass and the first-moment error for m c, so the same least squares identifies it; at a single
orientation the error hides in b, which is why a check relative to the last zero cannot see a wrong payload.
"""

import numpy as np

from wrench_act.arm.interface import PayloadCheck
from wrench_act.control.handle_gravity import fit_gravity_load


def fit_payload_error(
    readings_in_flange: np.ndarray,
    r_base_flanges: np.ndarray,
    gravity_base_m_s2: np.ndarray,
    configured_mass_kg: float,
    configured_cog_m: tuple[float, float, float],
) -> PayloadCheck:
    """The payload error from (n, 6) mean readings at rest (the environment's wrench on the tool, payload-
    compensated: N, Nm, flange frame, torque about the flange) at (n, 3, 3) flange rotations. Raises `ValueError`
    when the orientations do not identify it (see `fit_gravity_load`)."""
    fit = fit_gravity_load(readings_in_flange, r_base_flanges, gravity_base_m_s2)
    return PayloadCheck(
        configured_mass_kg=float(configured_mass_kg),
        configured_cog_m=tuple(float(v) for v in configured_cog_m),
        mass_error_kg=fit.mass_kg,
        first_moment_error_kg_m=tuple(float(v) for v in fit.first_moment_kg_m),
        residual_force_n=fit.residual_force_n,
        residual_torque_nm=fit.residual_torque_nm,
        poses=fit.poses,
    )


def payload_check_problems(
    check: PayloadCheck,
    max_mass_error_kg: float,
    max_moment_error_nm: float,
    max_residual_force_n: float,
    max_residual_torque_nm: float,
    gravity_m_s2: float,
) -> list[str]:
    """Why `check` fails its limits, one clause each (empty: it passes). The first-moment error is judged as the
    largest torque it puts on the sensor, |m c - m_set c_set| |g| (Nm)."""
    problems = []
    if check.residual_force_n > max_residual_force_n or check.residual_torque_nm > max_residual_torque_nm:
        problems.append(
            f"the fit's residual is {check.residual_force_n:.2f} N / {check.residual_torque_nm:.3f} Nm (limits "
            f"{max_residual_force_n} N / {max_residual_torque_nm} Nm): the tool was touched or moved, or a cable "
            "pulls on it"
        )
        return problems  # a poor fit says nothing about the payload
    if abs(check.mass_error_kg) > max_mass_error_kg:
        problems.append(
            f"payload_mass_kg is {check.configured_mass_kg:.3f} kg but the tool weighs {check.measured_mass_kg:.3f} "
            f"kg (off by {check.mass_error_kg:+.3f} kg, limit {max_mass_error_kg} kg)"
        )
    moment_nm = float(np.linalg.norm(check.first_moment_error_kg_m)) * gravity_m_s2
    if moment_nm > max_moment_error_nm:
        cog = ", ".join(f"{v:.4f}" for v in check.measured_cog_m)
        problems.append(
            f"payload_cog_m {list(check.configured_cog_m)} m leaves {moment_nm:.3f} Nm of the tool's weight "
            f"unmodelled (limit {max_moment_error_nm} Nm); the readings put it at ({cog}) m in the flange frame"
        )
    return problems

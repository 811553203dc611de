"""Convert action sequences between the pose and wrench action spaces through the impedance model.

Both directions use the model the pose action space executes (`control/impedance.py`, `PoseCommandLoop`):

    w_t = Kp (x_des_t - x_t) + Kd (xdot_des_t - xdot_t),   xdot_des_t = (x_des_t - x_des_{t-1}) / dt,

with xdot_des_0 = 0, the recorded TCP pose x_t and twist xdot_t (base frame, m, rad). Pose -> wrench evaluates it.
Wrench -> pose solves the paper's argmin_{x_des} || Kp (x_des - x) + Kd (xdot_des - xdot) - w ||: the model is
linear in x_des_t given x_des_{t-1}, so the minimum is exact (zero residual) and found step by step,

    (Kp + Kd/dt) e_t = w_t + Kd xdot_t - (Kd/dt) (x_t - x_des_{t-1}),    e_t = x_des_t - x_t,

a recursion that is stable because Kd/dt / (Kp + Kd/dt) < 1. For orientation the differences are rotation
vectors, composed to first order (e_t - log(R_des_{t-1} R_t^T)); exact for translation.
"""

import numpy as np

from wrench_act.control.impedance import ImpedanceGains, apply_pose_error, pose_error


def pose_to_wrench(targets: np.ndarray, poses: np.ndarray, twists: np.ndarray, gains: ImpedanceGains, dt: float) -> np.ndarray:
    """(T, 6) wrench actions (N, Nm) from (T, 6) pose targets, recorded poses and twists of one episode."""
    kp, kd = gains.kp, gains.kd
    out = np.zeros_like(targets, dtype=float)
    prev = None
    for t in range(len(targets)):
        twist_des = np.zeros(6) if prev is None else pose_error(targets[t], prev) / dt
        out[t] = kp * pose_error(targets[t], poses[t]) + kd * (twist_des - twists[t])
        prev = targets[t]
    return out


def wrench_to_pose(wrenches: np.ndarray, poses: np.ndarray, twists: np.ndarray, gains: ImpedanceGains, dt: float) -> np.ndarray:
    """(T, 6) pose targets (m, rotation vector rad) whose impedance wrench equals the recorded wrench actions."""
    kp, kd = gains.kp, gains.kd
    out = np.zeros_like(wrenches, dtype=float)
    prev = None
    for t in range(len(wrenches)):
        if prev is None:
            error = (wrenches[t] + kd * twists[t]) / kp
        else:
            lag = pose_error(prev, poses[t])  # x_des_{t-1} - x_t
            error = (wrenches[t] + kd * twists[t] + (kd / dt) * lag) / (kp + kd / dt)
        out[t] = apply_pose_error(poses[t], error)
        prev = out[t]
    return out

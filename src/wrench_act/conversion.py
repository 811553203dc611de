"""Convert action sequences between the pose and wrench action spaces through the impedance model.

Both directions use the model the pose action space executes (`control/impedance.py`, `PoseCommandLoop`):

    w_t = Kp (x_des_t - x_t) + Kd (xdot_des_t - xdot_t),   xdot_des_t = (x_des_t - x_des_{t-1}) / dt,

with xdot_des_0 = 0, the recorded TCP pose x_t and twist xdot_t (base frame, m, rad). Pose -> wrench evaluates it.
Wrench -> pose solves the paper's argmin_{x_des} || Kp (x_des - x) + Kd (xdot_des - xdot) - w ||: the model is
linear in x_des_t given x_des_{t-1}, so the minimum is exact (zero residual) and found step by step,

    (Kp + Kd/dt) e_t = w_t + Kd xdot_t - (Kd/dt) (x_t - x_des_{t-1}),    e_t = x_des_t - x_t,

a recursion that is stable because Kd/dt / (Kp + Kd/dt) < 1. For orientation the differences are rotation
vectors, composed to first order (e_t - log(R_des_{t-1} R_t^T)); exact for translation.

A wrench action is executed as w_cmd = w_pred - Kd_law xdot (`control/wrench_law.py`). With `law_kd` given, the
conversion accounts for that damping (w_pred = w_impedance + Kd_law xdot), so that replaying converted actions
commands the wrench the impedance controller commanded; with `law_kd=None` it is the bare impedance wrench.
"""

import numpy as np

from wrench_act.control.impedance import ImpedanceGains, apply_pose_error, pose_error


def pose_to_wrench(
    targets: np.ndarray,
    poses: np.ndarray,
    twists: np.ndarray,
    gains: ImpedanceGains,
    dt: float,
    law_kd: np.ndarray | None = None,
) -> np.ndarray:
    """(T, 6) wrench actions (N, Nm) from (T, 6) pose targets, recorded poses and twists of one episode."""
    kp, kd = gains.kp, gains.kd
    law = np.zeros(6) if law_kd is None else np.asarray(law_kd)
    out = np.zeros_like(targets, dtype=float)
    prev = None
    for t in range(len(targets)):
        twist_des = np.zeros(6) if prev is None else pose_error(targets[t], prev) / dt
        out[t] = kp * pose_error(targets[t], poses[t]) + kd * (twist_des - twists[t]) + law * twists[t]
        prev = targets[t]
    return out


def wrench_to_pose(
    wrenches: np.ndarray,
    poses: np.ndarray,
    twists: np.ndarray,
    gains: ImpedanceGains,
    dt: float,
    law_kd: np.ndarray | None = None,
) -> np.ndarray:
    """(T, 6) pose targets (m, rotation vector rad) whose impedance wrench equals the recorded wrench actions."""
    kp, kd = gains.kp, gains.kd
    law = np.zeros(6) if law_kd is None else np.asarray(law_kd)
    out = np.zeros_like(wrenches, dtype=float)
    prev = None
    for t in range(len(wrenches)):
        w = wrenches[t] - law * twists[t]
        if prev is None:
            error = (w + kd * twists[t]) / kp
        else:
            lag = pose_error(prev, poses[t])  # x_des_{t-1} - x_t
            error = (w + kd * twists[t] + (kd / dt) * lag) / (kp + kd / dt)
        out[t] = apply_pose_error(poses[t], error)
        prev = out[t]
    return out

"""Physical measurements the task rules share: contact forces between named geoms, release, and tilt."""

import mujoco
import numpy as np

# Pad faces stand this far from the tcp axis with the fingers open (m); closing by q brings them to OPEN - q.
PAD_OPEN_HALF_GAP_M = 0.035
# A part counts as released once the pads stand at least this far clear of its faces (m).
RELEASE_CLEARANCE_M = 0.003


def normal_force_n(model: mujoco.MjModel, data: mujoco.MjData, geoms_a: set[int], geoms_b: set[int]) -> float:
    """Sum of contact normal forces between any geom of `geoms_a` and any of `geoms_b` (N)."""
    total, force = 0.0, np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if (c.geom1 in geoms_a and c.geom2 in geoms_b) or (c.geom2 in geoms_a and c.geom1 in geoms_b):
            mujoco.mj_contactForce(model, data, i, force)
            total += force[0]
    return total


class GripperRelease:
    """Whether the finger pads still hold a part whose grasped faces stand `half_width_m` off the tcp axis."""

    def __init__(self, model: mujoco.MjModel, part_geoms: set[int], half_width_m: float) -> None:
        self._pads = {model.geom("left_finger_pad").id, model.geom("right_finger_pad").id}
        self._finger_qpos = model.jnt_qposadr[model.joint("left_finger_joint").id]
        self._part_geoms = part_geoms
        self._half_width_m = half_width_m

    def is_held(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        clearance = PAD_OPEN_HALF_GAP_M - data.qpos[self._finger_qpos] - self._half_width_m
        return clearance < RELEASE_CLEARANCE_M or normal_force_n(model, data, self._pads, self._part_geoms) > 0.0


def seat_outcome(bottom: np.ndarray, seat: np.ndarray, tilt: float, held: bool) -> dict[str, float]:
    """Where a placed part's bottom (m, base frame) ended relative to its seat: horizontal and vertical error (mm),
    tilt (deg), and whether the gripper still holds it (0/1)."""
    return {
        "seat_xy_error_mm": round(1e3 * float(np.linalg.norm(bottom[:2] - seat[:2])), 2),
        "seat_z_error_mm": round(1e3 * float(bottom[2] - seat[2]), 2),
        "tilt_deg": round(float(np.rad2deg(tilt)), 2),
        "held": float(held),
    }


def tilt_rad(data: mujoco.MjData, body_id: int) -> float:
    """Angle between a body's z axis and the vertical (rad)."""
    z_axis = data.xmat[body_id].reshape(3, 3)[:, 2]
    return float(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))

"""Peg insertion: a square peg held in the gripper goes into a square hole a fraction of a millimetre wider.

Success rule: the peg tip is at least `success_depth_m` below the hole entrance and within the hole's
clearance of the hole axis (it is in the hole, not pressed beside it).
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from wrench_act.sim.tasks.base import Task

# Tool orientation, in the hole frame, with the square peg's faces parallel to the hole's walls and the tool
# pointing down into the hole (tool x along hole -y): the home keyframe's orientation.
TOOL_IN_HOLE_FRAME = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class PegInsertionParams:
    """Randomisation and success parameters (m)."""

    # The hole block is placed uniformly within +- this of its nominal position, per episode (m).
    hole_xy_range_m: float = 0.04
    # Depth of the peg tip below the hole entrance that counts as inserted (m); the hole is 0.03 m deep.
    success_depth_m: float = 0.02
    # Lateral tolerance of the tip from the hole axis (m): half the total clearance plus solver slack.
    lateral_tolerance_m: float = 0.002
    # Total clearance, hole width minus peg width (m); None keeps the scene file's hole.
    clearance_m: float | None = None


# The four hole walls of the scene's block: (name, axis across the hole).
HOLE_WALLS = (("hole_wall_px", 0), ("hole_wall_nx", 0), ("hole_wall_py", 1), ("hole_wall_ny", 1))


class PegInsertion(Task):
    name = "peg_insertion"
    scene_file = "scene_peg_insertion.xml"
    time_limit_s = 15.0
    description = "Insert the peg into the hole."
    oracle_keys = ("hole_top",)

    def __init__(self, params: PegInsertionParams | None = None) -> None:
        self.params = params or PegInsertionParams()

    def build_model(self) -> mujoco.MjModel:
        if self.params.clearance_m is None:
            return super().build_model()
        spec = mujoco.MjSpec.from_file(str(self.scene_path))
        set_hole_clearance(spec, self.params.clearance_m)
        return spec.compile()

    def bind(self, model: mujoco.MjModel) -> None:
        self._block_id = model.body("hole_block").id
        self._hole_top_id = model.site("hole_top").id
        self._peg_tip_id = model.site("peg_tip").id
        self._nominal_block_pos = model.body_pos[self._block_id].copy()

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        r = self.params.hole_xy_range_m
        offset = rng.uniform(-r, r, size=2)
        model.body_pos[self._block_id][:2] = self._nominal_block_pos[:2] + offset

    def insertion_depth_m(self, data: mujoco.MjData) -> float:
        """How far the peg tip is below the hole entrance (m); negative above it."""
        return float(data.site_xpos[self._hole_top_id][2] - data.site_xpos[self._peg_tip_id][2])

    def lateral_error_m(self, data: mujoco.MjData) -> float:
        """Horizontal distance of the peg tip from the hole axis (m)."""
        return float(np.linalg.norm(data.site_xpos[self._peg_tip_id][:2] - data.site_xpos[self._hole_top_id][:2]))

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        p = self.params
        return self.insertion_depth_m(data) >= p.success_depth_m and self.lateral_error_m(data) <= p.lateral_tolerance_m

    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {
            "insertion_depth_mm": round(1e3 * self.insertion_depth_m(data), 2),
            "lateral_error_mm": round(1e3 * self.lateral_error_m(data), 2),
        }

    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        return {
            "tool_rotation": data.site_xmat[self._hole_top_id].reshape(3, 3) @ TOOL_IN_HOLE_FRAME,
            "hole_top": data.site_xpos[self._hole_top_id].copy(),
            "peg_tip": data.site_xpos[self._peg_tip_id].copy(),
        }


def set_hole_clearance(spec: mujoco.MjSpec, clearance_m: float) -> None:
    """Resize the block's walls so that the square hole is `clearance_m` wider than the peg; the block's outer
    size, the walls' height and the hole's centre stay."""
    if not 0.0 < clearance_m < 0.01:
        raise ValueError(f"peg clearance must be in (0, 10 mm), got {clearance_m} m")
    half_hole = spec.geom("peg").size[0] + clearance_m / 2
    block_half = spec.geom("hole_wall_px").pos[0] + spec.geom("hole_wall_px").size[0]
    wall_half = (block_half - half_hole) / 2
    for name, across in HOLE_WALLS:
        wall = spec.geom(name)
        sign = 1.0 if name.endswith("p" + "xy"[across]) else -1.0
        size, pos = np.array(wall.size), np.array(wall.pos)
        size[across], pos[across] = wall_half, sign * (half_hole + wall_half)
        if across == 1:
            size[0] = half_hole  # the y walls close the gap between the x walls
        wall.size, wall.pos = size, pos

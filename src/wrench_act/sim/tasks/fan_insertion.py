"""Fan insertion: pick the plastic fan part and mount it onto the metal casing's rib.

The part's two prongs straddle a 19 mm rib through a 20 mm slot (0.5 mm a side). Misaligned, a prong lands on
the rib's edge and jams there: that is contact and friction in the scene, not a scripted rule.
Success: the prongs rest on the casing top (the part's bottom within 2 mm of it), the part within 3 mm of the
mount point, upright (tilt < 10 deg), and released (no finger pad touches it and the pads stand 3 mm clear).
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from wrench_act.sim.tasks.base import Task
from wrench_act.sim.tasks.contacts import GripperRelease, seat_outcome, tilt_rad
from wrench_act.sim.tasks.pen_writing import TOOL_DOWN


@dataclass
class FanInsertionParams:
    part_xy_range_m: float = 0.01
    casing_xy_range_m: float = 0.015
    seat_tolerance_m: float = 0.003
    max_tilt_rad: float = np.deg2rad(10.0)


class FanInsertion(Task):
    name = "fan_insertion"
    scene_file = "scene_fan_insertion.xml"
    time_limit_s = 20.0
    description = "Pick up the fan and mount it onto the casing."
    oracle_keys = ("part_top", "place")

    def __init__(self, params: FanInsertionParams | None = None) -> None:
        self.params = params or FanInsertionParams()

    def bind(self, model: mujoco.MjModel) -> None:
        self._casing_id = model.body("casing").id
        self._fan_body = model.body("fan").id
        self._fan_qpos = model.jnt_qposadr[model.joint("fan_free").id]
        fan_geoms = {g for g in range(model.ngeom) if model.geom_bodyid[g] == self._fan_body}
        self._release = GripperRelease(model, fan_geoms, float(model.geom_size[model.geom("fan_housing").id][1]))
        self._mount_id = model.site("mount").id
        self._top_id = model.site("fan_top").id
        self._bottom_id = model.site("fan_bottom").id
        self._nominal_casing = model.body_pos[self._casing_id].copy()

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        p = self.params
        offset = rng.uniform(-p.casing_xy_range_m, p.casing_xy_range_m, 2)
        model.body_pos[self._casing_id][:2] = self._nominal_casing[:2] + offset
        data.qpos[self._fan_qpos : self._fan_qpos + 2] += rng.uniform(-p.part_xy_range_m, p.part_xy_range_m, 2)

    def is_held(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self._release.is_held(model, data)

    def seated(self, data: mujoco.MjData) -> bool:
        bottom, mount = data.site_xpos[self._bottom_id], data.site_xpos[self._mount_id]
        return (
            abs(bottom[2] - mount[2]) <= 0.002
            and float(np.linalg.norm(bottom[:2] - mount[:2])) <= self.params.seat_tolerance_m
        )

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        tilt = tilt_rad(data, self._fan_body)
        return self.seated(data) and tilt <= self.params.max_tilt_rad and not self.is_held(model, data)

    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        bottom, mount = data.site_xpos[self._bottom_id], data.site_xpos[self._mount_id]
        return seat_outcome(bottom, mount, tilt_rad(data, self._fan_body), self.is_held(model, data))

    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        mount = data.site_xpos[self._mount_id].copy()
        return {
            "tool_rotation": TOOL_DOWN,
            "part_top": data.site_xpos[self._top_id].copy(),
            "part_bottom": data.site_xpos[self._bottom_id].copy(),
            "place": mount,
            "entry": mount + np.array([0.0, 0.0, 0.008]),  # the rib top: where a misaligned prong lands
            "done": np.array(self.seated(data)),
        }

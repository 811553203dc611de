"""Fuse clipping: pick the fuse from a small area and clip it onto a top-hat rail with a firm snap-in.

The clip is a state machine driven by the measured fuse-on-detent contact force (N), evaluated every 2 ms:
closed -> snapped once that normal force stays above `snap_force_n` for `snap_time_s` (the clip plate stops
colliding and the fuse seats 6 mm lower on the rail), and stays snapped.
Success: snapped, the fuse's bottom on the rail (within 2 mm of its top), within `seat_tolerance_m` of the seat
along the rail, upright (tilt < 10 deg), and released (no finger pad touches it and the pads stand at least 3 mm
clear of its faces).
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from wrench_act.sim.tasks.base import Task
from wrench_act.sim.tasks.contacts import GripperRelease, normal_force_n, seat_outcome, tilt_rad
from wrench_act.sim.tasks.pen_writing import TOOL_DOWN


@dataclass
class FuseClippingParams:
    fuse_xy_range_m: float = 0.01  # the small pick area
    rail_xy_range_m: float = 0.015
    snap_force_n: float = 15.0
    snap_time_s: float = 0.03
    seat_tolerance_m: float = 0.005
    max_tilt_rad: float = np.deg2rad(10.0)


class FuseClipping(Task):
    name = "fuse_clipping"
    scene_file = "scene_fuse_clipping.xml"
    time_limit_s = 20.0
    description = "Pick up the fuse and clip it onto the rail."
    oracle_keys = ("part_top", "place")

    def __init__(self, params: FuseClippingParams | None = None) -> None:
        self.params = params or FuseClippingParams()
        self.snapped = False
        self._loaded_s = 0.0

    def bind(self, model: mujoco.MjModel) -> None:
        self._rail_id = model.body("rail").id
        self._fuse_body = model.body("fuse").id
        self._fuse_qpos = model.jnt_qposadr[model.joint("fuse_free").id]
        self._fuse_geom = model.geom("fuse").id
        self._detent_geom = model.geom("clip_detent").id
        self._release = GripperRelease(model, {self._fuse_geom}, float(model.geom_size[self._fuse_geom][1]))
        self._seat_id = model.site("seat").id
        self._top_id = model.site("fuse_top").id
        self._bottom_id = model.site("fuse_bottom").id
        self._detent_collision = (
            int(model.geom_contype[self._detent_geom]),
            int(model.geom_conaffinity[self._detent_geom]),
        )
        self._nominal_rail = model.body_pos[self._rail_id].copy()

    def _set_clip(self, model: mujoco.MjModel, closed: bool) -> None:
        contype, conaffinity = self._detent_collision if closed else (0, 0)
        model.geom_contype[self._detent_geom] = contype
        model.geom_conaffinity[self._detent_geom] = conaffinity

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        p = self.params
        model.body_pos[self._rail_id][:2] = self._nominal_rail[:2] + rng.uniform(
            -p.rail_xy_range_m, p.rail_xy_range_m, 2
        )
        data.qpos[self._fuse_qpos : self._fuse_qpos + 2] += rng.uniform(-p.fuse_xy_range_m, p.fuse_xy_range_m, 2)
        self.snapped, self._loaded_s = False, 0.0
        self._set_clip(model, closed=True)

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.snapped:
            return
        loaded = normal_force_n(model, data, {self._fuse_geom}, {self._detent_geom}) > self.params.snap_force_n
        self._loaded_s = self._loaded_s + model.opt.timestep if loaded else 0.0
        if self._loaded_s >= self.params.snap_time_s:
            self.snapped = True
            self._set_clip(model, closed=False)

    def is_held(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self._release.is_held(model, data)

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        p = self.params
        bottom, seat = data.site_xpos[self._bottom_id], data.site_xpos[self._seat_id]
        tilt = tilt_rad(data, self._fuse_body)
        on_rail = (
            abs(bottom[2] - seat[2]) <= 0.002 and float(np.linalg.norm(bottom[:2] - seat[:2])) <= p.seat_tolerance_m
        )
        return self.snapped and on_rail and tilt <= p.max_tilt_rad and not self.is_held(model, data)

    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        bottom, seat = data.site_xpos[self._bottom_id], data.site_xpos[self._seat_id]
        held = self.is_held(model, data)
        return {"snapped": float(self.snapped), **seat_outcome(bottom, seat, tilt_rad(data, self._fuse_body), held)}

    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        return {
            "tool_rotation": TOOL_DOWN,
            "part_top": data.site_xpos[self._top_id].copy(),
            "part_bottom": data.site_xpos[self._bottom_id].copy(),
            "place": data.site_xpos[self._seat_id].copy(),  # where the part's bottom goes
            "entry": data.site_xpos[self._seat_id] + np.array([0.0, 0.0, 0.006]),  # the clip plate it lands on
            "done": np.array(self.snapped),  # what the person waits for before letting go
        }

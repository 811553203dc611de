"""Industrial connector: insert the grasped male plug into the fixed female socket, past its latch detent.

The latch is a state machine driven by the measured plug-on-detent contact force (N), evaluated every 2 ms:
  closed -> snapped once that normal force stays above `detent_force_n` for `detent_time_s` (the latch springs give
  way: the detent plate stops colliding; the plug landing on the plate is a shorter transient and does not snap
  it), and stays snapped. Success: latch snapped and the plug tip at least `success_depth_m` below the
  socket entrance, within the clearance of the socket axis. Pushing gently, or misaligned on the rim, never snaps.
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from wrench_act.sim.tasks.base import Task
from wrench_act.sim.tasks.contacts import normal_force_n
from wrench_act.sim.tasks.peg_insertion import TOOL_IN_HOLE_FRAME


@dataclass
class ConnectorParams:
    socket_xy_range_m: float = 0.04
    detent_force_n: float = 20.0  # the latch needs a firm push
    detent_time_s: float = 0.03
    success_depth_m: float = 0.025  # fully home: the socket is 0.03 m deep, the detent at 0.008 m
    lateral_tolerance_m: float = 0.002


class ConnectorInsertion(Task):
    name = "connector_insertion"
    scene_file = "scene_connector_insertion.xml"
    time_limit_s = 15.0
    description = "Plug the connector into the socket."
    oracle_keys = ("hole_top",)

    def __init__(self, params: ConnectorParams | None = None) -> None:
        self.params = params or ConnectorParams()
        self.latched = False
        self._loaded_s = 0.0

    def bind(self, model: mujoco.MjModel) -> None:
        self._socket_id = model.body("socket").id
        self._top_id = model.site("socket_top").id
        self._tip_id = model.site("plug_tip").id
        self._plug_geom = model.geom("plug").id
        self._detent_geom = model.geom("detent").id
        self._detent_contype = int(model.geom_contype[self._detent_geom])
        self._detent_conaffinity = int(model.geom_conaffinity[self._detent_geom])
        self._nominal = model.body_pos[self._socket_id].copy()

    def _set_latch(self, model: mujoco.MjModel, closed: bool) -> None:
        model.geom_contype[self._detent_geom] = self._detent_contype if closed else 0
        model.geom_conaffinity[self._detent_geom] = self._detent_conaffinity if closed else 0

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        r = self.params.socket_xy_range_m
        model.body_pos[self._socket_id][:2] = self._nominal[:2] + rng.uniform(-r, r, size=2)
        self.latched = False
        self._loaded_s = 0.0
        self._set_latch(model, closed=True)

    def detent_force_n(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Normal force of the plug on the detent plate (N)."""
        return normal_force_n(model, data, {self._plug_geom}, {self._detent_geom})

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self.latched:
            return
        loaded = self.detent_force_n(model, data) > self.params.detent_force_n
        self._loaded_s = self._loaded_s + model.opt.timestep if loaded else 0.0
        if self._loaded_s >= self.params.detent_time_s:
            self.latched = True
            self._set_latch(model, closed=False)

    def insertion_depth_m(self, data: mujoco.MjData) -> float:
        return float(data.site_xpos[self._top_id][2] - data.site_xpos[self._tip_id][2])

    def lateral_error_m(self, data: mujoco.MjData) -> float:
        """Horizontal distance of the plug tip from the socket axis (m)."""
        return float(np.linalg.norm(data.site_xpos[self._tip_id][:2] - data.site_xpos[self._top_id][:2]))

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        p = self.params
        return (
            self.latched
            and self.insertion_depth_m(data) >= p.success_depth_m
            and self.lateral_error_m(data) <= p.lateral_tolerance_m
        )

    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {
            "latched": float(self.latched),
            "insertion_depth_mm": round(1e3 * self.insertion_depth_m(data), 2),
            "lateral_error_mm": round(1e3 * self.lateral_error_m(data), 2),
        }

    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        return {
            "tool_rotation": data.site_xmat[self._top_id].reshape(3, 3) @ TOOL_IN_HOLE_FRAME,
            "hole_top": data.site_xpos[self._top_id].copy(),
            "peg_tip": data.site_xpos[self._tip_id].copy(),
        }

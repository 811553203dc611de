"""Pen writing: draw a line on paper lying on a cardboard box, pressing neither too little nor too much.

Success rule, from the measured pen-paper normal force F (N), evaluated every 2 ms cycle:
  * ink is laid only while F_write_min <= F <= F_puncture: the pen tip's horizontal path length drawn in that band
    is the line length;
  * the cardboard is punctured once F stays above F_puncture for `puncture_time_s` (the tip must load the
    cardboard, a touch-down transient does not); a latched state: a punctured sheet stays failed;
  * success: a line of at least `line_length_m` and no puncture.
`PenWritingRaised` is the same scene with the box 2.5 cm higher (the robustness ablation; not for training).
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from wrench_act.sim.tasks.base import Task
from wrench_act.sim.tasks.contacts import normal_force_n

# The tool pointing down with tool x along base -y: the home orientation, which the person keeps while writing.
TOOL_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class PenWritingParams:
    """Randomisation and the physical thresholds of writing (m, N)."""

    box_xy_range_m: float = 0.02
    box_raise_m: float = 0.0
    line_length_m: float = 0.05
    write_min_force_n: float = 1.0  # below this the pen leaves no line
    puncture_force_n: float = 12.0  # held above this the pen goes through the paper into the cardboard
    puncture_time_s: float = 0.05


class PenWriting(Task):
    name = "pen_writing"
    scene_file = "scene_pen_writing.xml"
    time_limit_s = 15.0
    description = "Draw a line on the paper."
    oracle_keys = ("paper_top", "line_start")

    def __init__(self, params: PenWritingParams | None = None) -> None:
        self.params = params or PenWritingParams()
        self.reset_state()

    def reset_state(self) -> None:
        self.line_length_m = 0.0
        self.punctured = False
        self.max_force_n = 0.0
        self._overload_s = 0.0
        self._last_ink_xy: np.ndarray | None = None

    def bind(self, model: mujoco.MjModel) -> None:
        self._box_id = model.body("box").id
        self._paper_geom = model.geom("paper").id
        self._pen_geom = model.geom("pen").id
        self._paper_top_id = model.site("paper_top").id
        self._pen_tip_id = model.site("pen_tip").id
        self._nominal_box_pos = model.body_pos[self._box_id].copy()

    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        r = self.params.box_xy_range_m
        pos = self._nominal_box_pos.copy()
        pos[:2] += rng.uniform(-r, r, size=2)
        pos[2] += self.params.box_raise_m
        model.body_pos[self._box_id] = pos
        self.reset_state()

    def contact_force_n(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Normal force between pen and paper (N), summed over their contacts."""
        return normal_force_n(model, data, {self._pen_geom}, {self._paper_geom})

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        force = self.contact_force_n(model, data)
        self.max_force_n = max(self.max_force_n, force)
        self._overload_s = self._overload_s + model.opt.timestep if force > self.params.puncture_force_n else 0.0
        if self._overload_s >= self.params.puncture_time_s:
            self.punctured = True
        tip_xy = data.site_xpos[self._pen_tip_id][:2].copy()
        if self.params.write_min_force_n <= force <= self.params.puncture_force_n:
            if self._last_ink_xy is not None:
                self.line_length_m += float(np.linalg.norm(tip_xy - self._last_ink_xy))
            self._last_ink_xy = tip_xy
        else:
            self._last_ink_xy = None

    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        return self.line_length_m >= self.params.line_length_m and not self.punctured

    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        return {
            "line_length_mm": round(1e3 * self.line_length_m, 2),
            "max_pen_force_n": round(self.max_force_n, 2),
            "punctured": float(self.punctured),
        }

    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        start = data.site_xpos[self._paper_top_id].copy()
        start[0] -= self.params.line_length_m / 2.0 + 0.01
        return {
            "tool_rotation": TOOL_DOWN,
            "paper_top": data.site_xpos[self._paper_top_id].copy(),
            "line_start": start,
            "line_direction": np.array([1.0, 0.0, 0.0]),
            "pen_tip": data.site_xpos[self._pen_tip_id].copy(),
            "line_length_m": np.array(self.line_length_m),
        }


class PenWritingRaised(PenWriting):
    name = "pen_writing_raised"
    description = "Draw a line on the paper."

    def __init__(self, params: PenWritingParams | None = None) -> None:
        super().__init__(params or PenWritingParams(box_raise_m=0.025))

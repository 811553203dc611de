"""What a twin task provides: its scene file, per-episode randomisation and its success rule."""

import abc
from pathlib import Path

import mujoco
import numpy as np

from wrench_act.package_files import ASSETS_DIR


class Task(abc.ABC):
    """A contact-rich task on the twin. Positions in the base frame (m)."""

    name: str
    scene_file: str
    # Episode time limit (s).
    time_limit_s: float
    # Natural-language task description stored with every frame.
    description: str
    # The `goal()` entries that make up the oracle-perception state (object positions, m, base frame): an option
    # for experiments that separate learning the force behaviour from learning to see, never a default input.
    oracle_keys: tuple[str, ...]

    @property
    def scene_path(self) -> Path:
        return ASSETS_DIR / self.scene_file

    def build_model(self) -> mujoco.MjModel:
        """Compile the task's scene; tasks with geometry parameters edit the scene before compiling."""
        return mujoco.MjModel.from_xml_path(str(self.scene_path))

    @abc.abstractmethod
    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve the names this task uses to ids, once."""

    @abc.abstractmethod
    def randomize(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
        """Place the task's objects for a new episode (before mj_forward)."""

    def update(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Called after every 2 ms force-mode cycle: tasks with memory (a drawn line, a latched detent) track it."""

    @abc.abstractmethod
    def is_success(self, model: mujoco.MjModel, data: mujoco.MjData) -> bool:
        """The task's physical success rule on the current state."""

    @abc.abstractmethod
    def outcome(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, float]:
        """How far the episode got, in the task's own physical terms (names carry the unit: `_mm`, `_deg`, `_n`;
        flags are 0 or 1): what a failed episode's log says about where it failed."""

    @abc.abstractmethod
    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Privileged goal information a scripted operator may use (what a person sees in the scene)."""

    def oracle_state_names(self) -> list[str]:
        """Names of the oracle-perception values, e.g. `hole_top.x` (m, base frame)."""
        return [f"{key}.{axis}" for key in self.oracle_keys for axis in "xyz"]

    def oracle_state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The task's object positions from the simulator (float32, m, base frame), in `oracle_state_names` order:
        what a perfect perception system would read from the images."""
        goal = self.goal(model, data)
        return np.concatenate([np.asarray(goal[key], dtype=np.float32).reshape(3) for key in self.oracle_keys])

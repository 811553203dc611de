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
    def goal(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
        """Privileged goal information a scripted operator may use (what a person sees in the scene)."""

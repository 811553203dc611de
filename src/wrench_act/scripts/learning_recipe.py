"""Each task's CPU learning recipe: the settings of every stage of `wrench-act-demo`, as data.

The recipes live in the packaged `configs/learning_recipes.json`: a `default` recipe and, per task, only the
fields in which that task differs, and the spec of the backbone that all tasks share (`shared_backbone`). One
recipe per task is shared by all of that task's policies (bilateral wrench, VR pose, and the converted
datasets' policies), so that they differ in action space and interface only, never in tuning effort.
`train_config` names a packaged stock `lerobot-train` config, and `train_overrides` are extra `lerobot-train`
arguments (`{"policy.chunk_size": 50}` becomes `--policy.chunk_size=50`), so a recipe is reproduced by hand
with the stock CLIs.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from wrench_act.package_files import packaged_config
from wrench_act.scripts.shared_backbone import SharedBackboneSpec

RECIPES_FILE = "learning_recipes.json"
BACKBONE_STARTS = ("shared", "own")


@dataclass(frozen=True)
class LearningRecipe:
    """How one task's policies are trained and evaluated on the twin.

    Args:
        train_config: A packaged `lerobot-train` config file name.
        train_overrides: Extra `lerobot-train` arguments, name (without `--`) to value.
        episodes: Scripted demonstrations to generate.
        demo_disturbance_n: Per-axis standard deviation of the random force added to what the follower
            executes while the experts demonstrate (N, base frame; 0: none), so that the demonstrations show
            recoveries (`wrench_act.sim.demo_disturbance`).
        demo_disturbance_time_constant_s: That force's correlation time [s].
        backbone: Where the camera backbone starts: "shared" (the machine's backbone pretrained on every
            task, `shared_backbone`) or "own" (pretrained on this run's demonstrations).
        pretrain_steps: Pretraining steps of an "own" backbone (0: it starts at random).
        pretrain_camera: The camera whose frames pretrain an "own" backbone.
        camera_height: Image height of every camera [pixels].
        camera_width: Image width of every camera [pixels].
        train_steps: `lerobot-train` optimiser steps.
        batch_size: `lerobot-train` batch size.
        n_action_steps: Actions executed per inference at evaluation (at 50 Hz).
        eval_episodes: Evaluation episodes, on scenes never seen in training.
    """

    train_config: str = "train_wrench_act_cpu.json"
    train_overrides: dict[str, object] = field(default_factory=dict)
    episodes: int = 200
    demo_disturbance_n: float = 0.0
    demo_disturbance_time_constant_s: float = 0.3
    backbone: str = "own"
    pretrain_steps: int = 400
    pretrain_camera: str = "wrist"
    camera_height: int = 96
    camera_width: int = 128
    train_steps: int = 1600
    batch_size: int = 8
    n_action_steps: int = 10
    eval_episodes: int = 50

    def __post_init__(self) -> None:
        if self.backbone not in BACKBONE_STARTS:
            raise ValueError(f"recipe backbone must be one of {list(BACKBONE_STARTS)}; got {self.backbone!r}")

    def train_config_path(self) -> Path:
        return packaged_config(self.train_config)

    def train_arguments(self) -> list[str]:
        """`train_overrides` as `lerobot-train` command-line arguments (lists and dicts as JSON)."""
        return [
            f"--{name}={value if isinstance(value, str) else json.dumps(value)}"
            for name, value in self.train_overrides.items()
        ]


def _recipe(fields: dict, where: str) -> LearningRecipe:
    known = {f.name for f in dataclasses.fields(LearningRecipe)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ValueError(f"{where}: unknown recipe fields {unknown}; known: {sorted(known)}")
    return LearningRecipe(**fields)


def _read(path: Path | None) -> tuple[dict, dict[str, dict]]:
    data = json.loads((path or packaged_config(RECIPES_FILE)).read_text())
    return data["default"], data["tasks"]


def shared_backbone_spec(path: Path | None = None) -> SharedBackboneSpec:
    """The spec of the backbone every task's "shared" recipe starts from."""
    data = json.loads((path or packaged_config(RECIPES_FILE)).read_text())
    return SharedBackboneSpec.from_dict(data["shared_backbone"])


def default_recipe(path: Path | None = None) -> LearningRecipe:
    """The recipe every task starts from."""
    return _recipe(_read(path)[0], "default")


def load_recipes(path: Path | None = None) -> dict[str, LearningRecipe]:
    """Every task's recipe: the file's `default` updated with the task's own fields (`train_overrides` merged)."""
    default, tasks = _read(path)
    recipes = {}
    for task, own in tasks.items():
        merged = {**default, **own}
        merged["train_overrides"] = {**default.get("train_overrides", {}), **own.get("train_overrides", {})}
        recipes[task] = _recipe(merged, f"recipe of task {task!r}")
    return recipes


def recipe_for(task: str, path: Path | None = None) -> LearningRecipe:
    """The recipe of `task`; a task without one is an error naming those that have one."""
    recipes = load_recipes(path)
    if task not in recipes:
        raise KeyError(f"no learning recipe for task {task!r}; recipes exist for {sorted(recipes)}")
    return recipes[task]


def differences_from_default(task: str, path: Path | None = None) -> dict[str, object]:
    """The fields in which `task`'s recipe differs from the default recipe (for reports and tables)."""
    recipe, default = recipe_for(task, path), default_recipe(path)
    out: dict[str, object] = {}
    for f in dataclasses.fields(LearningRecipe):
        mine, base = getattr(recipe, f.name), getattr(default, f.name)
        if f.name == "train_overrides":
            out.update({f"train.{k}": v for k, v in mine.items() if base.get(k) != v})
        elif mine != base:
            out[f.name] = mine
    return out

"""Each task's learning recipe is data: it loads, names only known settings and a packaged lerobot-train config,
and that config with the recipe's overrides trains under stock lerobot-train."""

import json
from pathlib import Path

import pytest

from tests.cli import run_cli, train_briefly
from wrench_act.package_files import packaged_config
from wrench_act.scripts.learning_recipe import load_recipes, recipe_for, shared_backbone_spec
from wrench_act.sim.tasks import TRAINING_TASKS

H, W = 32, 48


def test_every_training_task_has_a_recipe_whose_shared_backbone_sees_its_images() -> None:
    recipes = load_recipes()
    assert sorted(recipes) == sorted(TRAINING_TASKS)
    spec = shared_backbone_spec()
    assert sorted(spec.tasks) == sorted(TRAINING_TASKS)
    for task, recipe in recipes.items():
        assert recipe.train_config_path().is_file(), task
        if recipe.backbone == "shared":
            assert (recipe.camera_height, recipe.camera_width) == (spec.camera_height, spec.camera_width), task


def test_a_recipe_with_an_unknown_setting_is_refused_by_name(tmp_path: Path) -> None:
    recipes = json.loads(packaged_config("learning_recipes.json").read_text())
    recipes["tasks"]["peg_insertion"]["epochs"] = 3
    path = tmp_path / "recipes.json"
    path.write_text(json.dumps(recipes))
    with pytest.raises(ValueError, match="epochs"):
        recipe_for("peg_insertion", path)
    with pytest.raises(KeyError, match="peg_insertion"):
        recipe_for("pick_and_place")  # a task without a recipe: the error lists those with one


@pytest.mark.slow
@pytest.mark.parametrize("task", TRAINING_TASKS)
def test_each_task_recipe_trains_a_few_steps_under_stock_lerobot_train(task: str, tmp_path: Path) -> None:
    recipe = recipe_for(task)
    root = tmp_path / "ds"
    gen = run_cli(
        "wrench-act-generate", f"--repo-id=local/{task}", f"--root={root}", f"--task={task}", "--num-episodes=1",
        f"--camera-height={H}", f"--camera-width={W}",
    )  # fmt: skip
    assert gen.returncode == 0, gen.stdout[-3000:]
    checkpoint = train_briefly(
        f"local/{task}", root, tmp_path / "train", f"--config_path={recipe.train_config_path()}",
        *recipe.train_arguments(),
    )  # fmt: skip
    saved = json.loads((checkpoint / "train_config.json").read_text())
    for name, value in recipe.train_overrides.items():
        section, field = name.split(".", 1) if "." in name else (None, name)
        assert (saved[section][field] if section else saved[field]) == value, name

"""The hub card of a twin dataset: what a stranger needs to reuse it, built from the dataset's own files.

A dataset made by `wrench-act-generate` keeps its generation record in `meta/wrench_act_generation.json` (or, once
merged from shards, `meta/wrench_act_shards.json`); one made by `wrench-act-convert` keeps its conversion record
in `meta/wrench_act_conversion.json`, with the record of the dataset it was converted from. The card says the
task and its success rule (the task module's own description), the collection style and the scripted operator
with its settings, the action space, the conversion's impedance model and gains, the task's geometry and
tolerances (clearances), the camera sizes, the frame rate and the episode count. It fills LeRobot's own card
template (`create_lerobot_dataset_card`), the card `LeRobotDataset.push_to_hub` uploads.
"""

import dataclasses
import inspect
import json
from dataclasses import dataclass, field
from pathlib import Path

from wrench_act.features import action_space_of
from wrench_act.package_files import packaged_config
from wrench_act.sim.operators import OPERATORS, VR_OPERATORS
from wrench_act.sim.tasks import make_task

CARD_CONFIG = "dataset_card.json"
GENERATION_FILE = "wrench_act_generation.json"
SHARDS_FILE = "wrench_act_shards.json"
CONVERSION_FILE = "wrench_act_conversion.json"
CARD_FILE = "README.md"
STYLE_TEXT = {
    "bilateral": "bilateral teleoperation: the person pushes the leader arm's handle, its F/T wrench drives the "
    "follower's force mode, and the follower's pose is mirrored back to the leader",
    "vr": "VR teleoperation: the person moves a hand controller, its pose drives the follower through a "
    "Cartesian impedance controller",
}


@dataclass
class CardFields:
    """LeRobot's card template values (`dataset_description`, `paper`, ...) and the card's extra tags."""

    template: dict[str, str]
    tags: list[str] = field(default_factory=list)


def generation_record(root: Path) -> dict:
    """How the dataset at `root` was generated: task, style, seed, fps and every attempt (seed, success)."""
    meta = Path(root) / "meta"
    if (meta / CONVERSION_FILE).exists():
        return json.loads((meta / CONVERSION_FILE).read_text())["source_generation"]
    if (meta / GENERATION_FILE).exists():
        return json.loads((meta / GENERATION_FILE).read_text())
    if (meta / SHARDS_FILE).exists():
        shards = json.loads((meta / SHARDS_FILE).read_text())
        return {**shards[0], "attempts": [a for shard in shards for a in shard["attempts"]], "shards": len(shards)}
    raise FileNotFoundError(f"{root} has no wrench-act generation or conversion record under meta/")


def _first_paragraph(obj: object) -> str:
    return " ".join((inspect.getdoc(obj) or "").split("\n\n")[0].split())


def _table(rows: list[tuple[str, object]]) -> str:
    return "\n".join(["| | |", "| --- | --- |", *(f"| {name} | {value} |" for name, value in rows)])


def _seed_ranges(seeds: list[int]) -> str:
    """`0-41, 10000-10040`: the scene seeds as runs of consecutive seeds."""
    runs: list[list[int]] = []
    for seed in sorted(seeds):
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def _settings_table(settings: object) -> str:
    rows = [(f"`{f.name}`", getattr(settings, f.name)) for f in dataclasses.fields(settings)]
    return _table(rows)


def card_fields(root: Path) -> CardFields:
    """The card of the dataset at `root`, from its `meta/` files and the task and operator it names."""
    root = Path(root)
    info = json.loads((root / "meta" / "info.json").read_text())
    generation = generation_record(root)
    conversion_file = root / "meta" / CONVERSION_FILE
    conversion = json.loads(conversion_file.read_text()) if conversion_file.exists() else None
    task = make_task(generation["task"])
    style = generation.get("style", "bilateral")
    operator = (OPERATORS if style == "bilateral" else VR_OPERATORS)[task.name]
    attempts = generation["attempts"]
    kept = sum(a["success"] for a in attempts)
    cameras = {
        name.removeprefix("observation.images."): feature["shape"]
        for name, feature in info["features"].items()
        if name.startswith("observation.images.")
    }
    action_names = info["features"]["action"]["names"]
    action_space = action_space_of(action_names)
    summary = [
        ("task", f"`{task.name}`: {task.description}"),
        ("collection", STYLE_TEXT[style]),
        ("operator", f"scripted, `{operator.__name__}`: {_first_paragraph(inspect.getmodule(operator))}"),
        ("action space", f"{action_space}: `{'`, `'.join(action_names)}` (base frame; N, Nm or m, rad)"),
        ("episodes", f"{info['total_episodes']} (the operator succeeded in {kept} of {len(attempts)} attempts)"),
        ("scene seeds of the successful attempts", _seed_ranges([a["seed"] for a in attempts if a["success"]])),
        ("frame rate", f"{info['fps']} Hz"),
        ("cameras", ", ".join(f"{name} {shape[0]} x {shape[1]}" for name, shape in cameras.items())),
        ("time limit", f"{task.time_limit_s:g} s per episode"),
    ]
    if generation.get("disturbance_force_n", 0.0) > 0.0:
        summary.append(
            (
                "disturbance",
                f"a random push on the follower while demonstrating (Ornstein-Uhlenbeck, base frame, per-axis "
                f"standard deviation {generation['disturbance_force_n']:g} N, correlation time "
                f"{generation['disturbance_time_constant_s']:g} s; on a pose action the target offset push / Kp). "
                "The actions are the operator's commands; the follower executed them with the push added",
            )
        )
    sections = [
        f"Demonstrations of *{task.name}* on the wrench-act MuJoCo twin of the Wrench-ACT setup (two UR5e arms, "
        "force mode at 500 Hz), recorded with the `ur5e_follower` robot of the wrench-act LeRobot plugin.",
        _table(summary),
        "### The task and its success rule",
        inspect.getdoc(inspect.getmodule(type(task))) or "",
        "### The task's geometry and tolerances (m, N, s, rad)",
        _settings_table(task.params),
        "### The operator's settings (m, N, N/m, s)",
        _settings_table(operator(seed=0).params),
    ]
    if conversion:
        source = conversion["source"]
        sections += [
            "### Converted from another action space",
            f"The actions were converted from the {source['action_space']} actions of `{source['repo_id']}` "
            f"through the impedance model `{conversion['model']}` (dt {conversion['dt_s']} s); the observations "
            "are the source's.",
            _table([(f"`{k}`", v) for k, v in conversion["gains"].items()]),
        ]
        if conversion.get("execution_law_damping"):
            law = conversion["execution_law_damping"]
            sections.append("Execution-law damping: " + ", ".join(f"`{k}` {v}" for k, v in law.items()))
    paper = json.loads(packaged_config(CARD_CONFIG).read_text())
    template = {
        "dataset_description": "\n\n".join(sections),
        "paper": paper["paper"],
        "citation_bibtex": paper["citation_bibtex"],
        "license": paper["license"],
    }
    tags = [*paper["tags"], task.name, style, f"{action_space}-actions"]
    return CardFields(template, tags)


def write_card(root: Path, repo_id: str) -> Path:
    """Write the dataset's card as `README.md` in `root` (the file the hub shows); returns its path."""
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata
    from lerobot.datasets.utils import create_lerobot_dataset_card

    fields = card_fields(root)
    meta = LeRobotDatasetMetadata(repo_id, root=root)
    card = create_lerobot_dataset_card(tags=fields.tags, dataset_info=meta.info, repo_id=repo_id, **fields.template)
    path = Path(root) / CARD_FILE
    card.save(path)
    return path


def push_with_card(dataset, private: bool = False) -> None:
    """`LeRobotDataset.push_to_hub` with this dataset's card (`dataset` a LeRobotDataset on disk). A failed push
    raises RuntimeError saying the dataset is still complete on disk."""
    fields = card_fields(dataset.root)
    template = dict(fields.template)
    license_id = template.pop("license")
    try:
        dataset.push_to_hub(tags=fields.tags, license=license_id, private=private, **template)
    except Exception as e:
        raise RuntimeError(
            f"pushing {dataset.repo_id} to the Hugging Face hub failed ({type(e).__name__}: {e}); "
            f"the dataset is complete on disk at {dataset.root}, push it again later"
        ) from e

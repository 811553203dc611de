"""`wrench-act-demo`: the main job on the twin, from nothing to an evaluated policy of one task.

Every stage's settings come from the task's learning recipe (`configs/learning_recipes.json`,
`wrench_act.scripts.learning_recipe`); an argument given on the command line replaces the recipe's value.
`--policy_style bilateral` (default) trains the bilateral wrench policy (BW) on wrench actions,
`--policy_style vr` the VR pose policy (VP) on pose actions, with the same recipe. `--action_space` picks the
other action space for the same demonstrations, converted through the impedance model (`wrench-act-convert`):
the study's BP (bilateral demonstrations, pose actions) and VW (VR demonstrations, wrench actions).

1. generate scripted demonstrations (`wrench-act-generate`, one shard per core, merged),
2. start the camera backbone from the machine's shared backbone, pretrained once on every task's
   demonstrations to locate their objects, or pretrain it on this run's demonstrations
   (`wrench-act-pretrain-backbone`),
3. train `wrench_act` with stock `lerobot-train`, its backbone starting from step 2,
4. evaluate it with stock `lerobot-eval` on `wrench_act_sim` at 50 Hz,
5. print the success rate with its 95 % Wilson interval, the median 99th-percentile contact force and where
   everything is, and write `report.md` and `result.json` (with `--results_dir`, also `<task>.json` there).

A recipe finishes within about 45 minutes on a 2-core CPU; larger settings are arguments (`--episodes`,
`--train_steps`, `--device cuda`, ...), not code changes.
"""

import dataclasses
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from wrench_act.features import ACTION_SPACES, CAMERA_NAMES, action_names
from wrench_act.scripts.cli_args import (
    InputError,
    existing_file,
    flag,
    non_negative,
    one_of,
    parse_config,
    positive,
    run,
    unless_none,
)
from wrench_act.scripts.cli_args import output_dir as output_dir_check
from wrench_act.scripts.generate import SHARD_SEED_STRIDE, GenerateConfig, generate, generate_sharded
from wrench_act.scripts.learning_recipe import (
    BACKBONE_STARTS,
    LearningRecipe,
    differences_from_default,
    recipe_for,
    shared_backbone_spec,
)
from wrench_act.sim.operators import OPERATORS
from wrench_act.stats import wilson_interval
from wrench_act.study.cells import POLICIES

BIN = Path(sys.executable).parent
# --policy_style: the demonstrations' interface, and the action space its demonstrations record.
POLICY_STYLES = {"bilateral": "wrench", "vr": "pose"}
# Recipe fields that a command-line argument of the same name (with dashes) overrides.
RECIPE_ARGUMENTS = (
    "episodes", "demo_disturbance_n", "demo_disturbance_time_constant_s", "backbone", "pretrain_steps",
    "pretrain_camera", "camera_height", "camera_width", "train_steps", "batch_size", "n_action_steps",
    "eval_episodes",
)  # fmt: skip


def _run(cmd: list[str], log_path: Path) -> None:
    """Run a stock LeRobot CLI, streaming its output to a log file; raise with the log's tail on failure."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "HF_HUB_OFFLINE": "1"}
    with log_path.open("w") as log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    if proc.returncode != 0:
        tail = "\n".join(log_path.read_text().splitlines()[-40:])
        raise RuntimeError(f"{Path(cmd[0]).name} failed (exit {proc.returncode}); log {log_path}:\n{tail}")


def train_command(processes: int) -> list[str]:
    """The command that starts stock `lerobot-train` in `processes` data-parallel processes: itself for one,
    `accelerate launch --multi_gpu` for more (one process per GPU; on a CPU-only machine, with
    `--policy.device=cpu`, LeRobot's Accelerator runs them on the gloo backend), rendezvous on loopback."""
    if processes == 1:
        return [str(BIN / "lerobot-train")]
    import socket

    with socket.socket() as probe:  # a free port for the processes' rendezvous
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return [
        str(BIN / "accelerate"), "launch", "--multi_gpu", f"--num_processes={processes}", "--num_machines=1",
        "--mixed_precision=no", "--dynamo_backend=no", "--main_process_ip=127.0.0.1", f"--main_process_port={port}",
        str(BIN / "lerobot-train"),
    ]  # fmt: skip


def resolve_device(requested: str) -> str:
    """`requested`, or for "auto" the GPU when torch sees one, else the CPU."""
    if requested != "auto":
        return requested
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


def _trained_steps(checkpoint: Path) -> int:
    """The optimisation step a lerobot-train checkpoint was saved at."""
    from lerobot.common.train_utils import load_training_step
    from lerobot.utils.constants import TRAINING_STATE_DIR

    return load_training_step(checkpoint.parent / TRAINING_STATE_DIR)


def _refuse_other_steps(what: str, found: int, asked: int) -> None:
    """An earlier run's result is reused only when it has the asked-for steps, never evaluated under another label."""
    if found != asked:
        raise InputError(
            f"{what} for {found} steps, not the {asked} asked for; pass another --output_dir (the dataset can be "
            "copied there and is reused) or delete it"
        )


@dataclass
class DemoConfig:
    """The flags of `wrench-act-demo`. A stage setting left unset (None) takes the task's recipe value."""

    # New, empty, or an earlier demo's folder (it is resumed); default outputs/demo/<task>_<BW|BP|VW|VP>.
    output_dir: Path | None = flag(None, check=output_dir_check(("dataset", "train")))
    task: str = flag("peg_insertion", check=one_of(sorted(OPERATORS)))
    # bilateral: bilateral demonstrations, wrench actions (BW); vr: VR demonstrations, pose actions (VP).
    policy_style: str = flag("bilateral", check=one_of(sorted(POLICY_STYLES)))
    # The policy's action space; unset: the demonstrations' own. The other one trains on the demonstrations
    # converted through the impedance model (BP: bilateral, pose; VW: VR, wrench).
    action_space: str | None = flag(None, check=unless_none(one_of(ACTION_SPACES)))
    # The demonstrations' folder (default <output_dir>/dataset): runs of one task and style may share it, a
    # complete one is reused.
    dataset_dir: Path | None = None
    # Also record the result in <dir>/<task>.json.
    results_dir: Path | None = None
    # A learning recipes file (default: the packaged configs/learning_recipes.json).
    recipes: Path | None = flag(None, check=existing_file)
    # Scripted demonstrations to generate.
    episodes: int | None = flag(None, check=unless_none(positive))
    # The random force on the follower while the experts demonstrate (per-axis std, N; 0: none) and its
    # correlation time (s); the dataset records the experts' commands.
    demo_disturbance_n: float | None = flag(None, check=unless_none(non_negative))
    demo_disturbance_time_constant_s: float | None = flag(None, check=unless_none(positive))
    # Demonstration scenes start from this seed.
    seed: int = flag(0, check=non_negative)
    # Demonstrations generated side by side, about one per core (shard k from seed + k * SHARD_SEED_STRIDE).
    gen_jobs: int = flag(2, check=positive)
    # shared: the machine's backbone pretrained on every task; own: pretrained on this run's demonstrations.
    backbone: str | None = flag(None, check=unless_none(one_of(BACKBONE_STARTS)))
    # Pretraining steps of an own backbone; 0: a random backbone.
    pretrain_steps: int | None = flag(None, check=unless_none(non_negative))
    # The camera that pretrains the backbone.
    pretrain_camera: str | None = flag(None, check=unless_none(one_of(CAMERA_NAMES)))
    camera_height: int | None = flag(None, check=unless_none(positive))
    camera_width: int | None = flag(None, check=unless_none(positive))
    # A lerobot-train config.
    train_config: Path | None = flag(None, check=existing_file)
    train_steps: int | None = flag(None, check=unless_none(positive))
    batch_size: int | None = flag(None, check=unless_none(positive))
    # auto: cuda if present.
    device: str = flag("auto", check=one_of(("auto", "cpu", "cuda", "mps")))
    # Data-parallel training processes (one per GPU; gloo processes on a CPU), through `accelerate launch`. The
    # recipe's batch is split across them, so the effective batch and the steps stay the recipe's.
    train_processes: int = flag(1, check=positive)
    eval_episodes: int | None = flag(None, check=unless_none(positive))
    # Evaluation episodes run side by side, one process each (LeRobot's async vector env, `--eval.batch_size`).
    eval_batch_size: int = flag(1, check=positive)
    # Evaluation scenes, never seen in training.
    eval_seed: int = flag(100_000, check=non_negative)
    # Actions executed per inference at evaluation; 1 re-infers every 20 ms step, as in the paper.
    n_action_steps: int | None = flag(None, check=unless_none(positive))
    # Also log every evaluation step (`<output_dir>/eval/steps.jsonl`, the env's `step_log`), for
    # `benchmarks/failure_trace.py`.
    step_log: bool = False

    def check(self) -> None:
        """Resolve the recipe (every unset stage setting takes its value) and check the settings together."""
        self.recipe = _resolve_recipe(self)
        if self.action_space is None:
            self.action_space = POLICY_STYLES[self.policy_style]
        self.policy_name = next(
            name for name, pair in POLICIES.items() if pair == (self.policy_style, self.action_space)
        )
        if self.train_config is None:
            self.train_config = self.recipe.train_config_path()
        if self.output_dir is None:
            self.output_dir = Path("outputs/demo") / f"{self.task}_{self.policy_name}"
        if self.seed + self.gen_jobs * SHARD_SEED_STRIDE > self.eval_seed:
            raise ValueError(
                f"argument --eval_seed: {self.eval_seed} is within the demonstration seeds "
                f"({self.seed} to {self.seed + self.gen_jobs * SHARD_SEED_STRIDE}); evaluation scenes must be unseen"
            )
        policy = json.loads(self.train_config.read_text()).get("policy", {})
        chunk_size = int(self.recipe.train_overrides.get("policy.chunk_size", policy.get("chunk_size", 100)))
        cameras = self.recipe.train_overrides.get("policy.camera_names", policy.get("camera_names", list(CAMERA_NAMES)))
        if self.backbone == "shared":
            spec = shared_backbone_spec(self.recipes)
            if (spec.camera_height, spec.camera_width) != (self.camera_height, self.camera_width):
                raise ValueError(
                    f"argument --backbone: the shared backbone sees {spec.camera_height} x {spec.camera_width} "
                    f"images, not {self.camera_height} x {self.camera_width}; use --backbone own"
                )
            self.pretrain_camera = spec.pretraining.camera
            scenes_end = self.eval_seed + self.eval_episodes
            if max(spec.seed, self.eval_seed) < min(spec.seed + SHARD_SEED_STRIDE, scenes_end):
                raise ValueError(
                    f"argument --eval_seed: scenes {self.eval_seed}+ overlap the shared backbone's scenes "
                    f"({spec.seed} to {spec.seed + SHARD_SEED_STRIDE}); evaluation scenes must be unseen"
                )
        if self.pretrain_camera not in cameras and (self.backbone == "shared" or self.pretrain_steps):
            raise ValueError(
                f"argument --pretrain_camera: the policy of {self.train_config} does not see "
                f"{self.pretrain_camera!r} (its cameras: {cameras}); choose one of them or --backbone own "
                "--pretrain_steps 0"
            )
        if self.n_action_steps > chunk_size:
            raise ValueError(
                f"argument --n_action_steps: {self.n_action_steps} exceeds the policy's chunk_size ({chunk_size})"
            )
        if self.batch_size % self.train_processes:
            raise ValueError(
                f"argument --train_processes: the batch of {self.batch_size} does not split into "
                f"{self.train_processes} equal per-process batches"
            )


def parse_args(argv: list[str] | None = None) -> DemoConfig:
    return parse_config(DemoConfig, argv, "wrench-act-demo")


def _resolve_recipe(args: "DemoConfig") -> LearningRecipe:
    """The task's recipe with every stage argument given on the command line in place of its value; the
    resolved values are also set on `args`."""
    given = {name: getattr(args, name) for name in RECIPE_ARGUMENTS if getattr(args, name) is not None}
    recipe = dataclasses.replace(recipe_for(args.task, args.recipes), **given)
    for name in RECIPE_ARGUMENTS:
        setattr(args, name, getattr(recipe, name))
    return recipe


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    run("wrench-act-demo", lambda: demo(args))


def demo(args: DemoConfig) -> None:
    from wrench_act.provenance import git_commit

    # The code of this run is the code at its start: the stages' subprocesses import the package as they begin.
    args.commit_at_start = git_commit()
    out = args.output_dir.resolve()
    out.mkdir(parents=True, exist_ok=True)
    device = resolve_device(args.device)
    dataset_root = (args.dataset_dir or out / "dataset").resolve()
    train_dir = out / "train"
    eval_dir = out / "eval"
    episode_log = eval_dir / "episodes.jsonl"
    timings: dict[str, float] = {}
    action_space, policy_name = args.action_space, args.policy_name
    repo_id = f"local/{args.task}_{args.policy_style}_{POLICY_STYLES[args.policy_style]}"

    t = time.perf_counter()
    print(
        f"[1/4] generating {args.episodes} scripted {args.policy_style} demonstrations of {args.task}, "
        f"{args.gen_jobs} at a time ...",
        flush=True,
    )
    gen = GenerateConfig(
        repo_id=repo_id,
        root=dataset_root,
        task=args.task,
        style=args.policy_style,
        num_episodes=args.episodes,
        seed=args.seed,
        camera_height=args.camera_height,
        camera_width=args.camera_width,
        # Object positions for pretraining the backbone, outside the observations: the policy (any LeRobot
        # policy trained on this dataset) sees only the state and the images.
        object_labels=args.backbone == "own" and args.pretrain_steps > 0,
        disturbance_force_n=args.demo_disturbance_n,
        disturbance_time_constant_s=args.demo_disturbance_time_constant_s,
    )
    if args.gen_jobs > 1:
        generate_sharded(gen, args.gen_jobs, out / "shards")
    else:
        generate(gen)
    timings["generate_s"] = time.perf_counter() - t

    t = time.perf_counter()
    train_repo_id, train_root = _converted_stage(args, out, repo_id, dataset_root)
    timings["convert_s"] = time.perf_counter() - t

    t = time.perf_counter()
    backbone = _backbone_stage(args, out, repo_id, dataset_root)
    timings["pretrain_s"] = time.perf_counter() - t

    t = time.perf_counter()
    checkpoint = train_dir / "checkpoints" / "last" / "pretrained_model"
    if checkpoint.exists():
        trained_steps = _trained_steps(checkpoint)
        _refuse_other_steps(f"{train_dir} holds a policy trained", trained_steps, args.train_steps)
        print(f"[3/4] reusing the policy trained for {trained_steps} steps at {checkpoint}", flush=True)
    else:
        print(
            f"[3/4] training {policy_name} (wrench_act, {action_space} actions) for {args.train_steps} steps on "
            f"{device} (lerobot-train) ...",
            flush=True,
        )
        _run(
            [
                *train_command(args.train_processes),
                f"--config_path={args.train_config}",
                f"--dataset.repo_id={train_repo_id}",
                f"--dataset.root={train_root}",
                f"--steps={args.train_steps}",
                f"--save_freq={args.train_steps}",
                f"--batch_size={args.batch_size // args.train_processes}",  # per process: the recipe's in all
                f"--policy.device={device}",
                f"--output_dir={train_dir}",
                f"--policy.action_names={json.dumps(list(action_names(action_space)))}",
                *args.recipe.train_arguments(),
                *([f"--policy.pretrained_backbone_weights_path={backbone}"] if backbone else []),
            ],
            out / "train.log",
        )
    timings["train_s"] = time.perf_counter() - t

    t = time.perf_counter()
    print(f"[4/4] evaluating {args.eval_episodes} episodes with lerobot-eval at 50 Hz ...", flush=True)
    episodes = evaluate_policy(
        checkpoint,
        device=device,
        task=args.task,
        action_space=action_space,
        camera_size=(args.camera_height, args.camera_width),
        episodes=args.eval_episodes,
        seed=args.eval_seed,
        eval_dir=eval_dir,
        log_path=out / "eval.log",
        policy_arguments=[f"--policy.n_action_steps={args.n_action_steps}"],
        batch_size=args.eval_batch_size,
        step_log=args.step_log,
    )
    timings["eval_s"] = time.perf_counter() - t
    result = measured_result(out, episodes, timings, args)
    report = summarize(result, out, dataset_root, checkpoint, eval_dir, episode_log, args)
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    if args.results_dir is not None:
        record_result(result, args.results_dir / f"{args.task}.json")
        report += f"result recorded in {args.results_dir / f'{args.task}.json'}\n"
    print(report)


def evaluate_policy(
    checkpoint: Path,
    device: str,
    task: str,
    action_space: str,
    camera_size: tuple[int, int],
    episodes: int,
    seed: int,
    eval_dir: Path,
    log_path: Path,
    policy_arguments: tuple[str, ...] | list[str] = (),
    batch_size: int = 1,
    step_log: bool = False,
) -> list[dict]:
    """Stock `lerobot-eval` of `checkpoint` on `wrench_act_sim` at 50 Hz on the scenes `seed` .. `seed + episodes
    - 1`, `batch_size` at a time (LeRobot's async vector env, one process each); returns the env's episode log
    (`<eval_dir>/episodes.jsonl`: seed, success, p99 contact force per episode), one record per scene. With
    `step_log`, every step goes to `<eval_dir>/steps.jsonl` too.

    On a CPU the policy runs in float32 whatever precision it was trained in (`use_amp`): LeRobot's robot-side
    inference (`lerobot-record`, `lerobot-rollout`) autocasts on CUDA only, and the twin is evaluated as the robot
    runs the policy."""
    episode_log, steps = eval_dir / "episodes.jsonl", eval_dir / "steps.jsonl"
    episode_log.unlink(missing_ok=True)
    steps.unlink(missing_ok=True)
    _run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            f"--policy.device={device}",
            *(["--policy.use_amp=false"] if device == "cpu" else []),
            *policy_arguments,
            "--env.type=wrench_act_sim",
            f"--env.task={task}",
            f"--env.action_space={action_space}",
            f"--env.camera_height={camera_size[0]}",
            f"--env.camera_width={camera_size[1]}",
            f"--env.episode_log={episode_log}",
            *([f"--env.step_log={steps}"] if step_log else []),
            f"--eval.n_episodes={episodes}",
            f"--eval.batch_size={batch_size}",
            f"--eval.use_async_envs={str(batch_size > 1).lower()}",
            f"--seed={seed}",
            f"--output_dir={eval_dir}",
        ],
        log_path,
    )
    return read_episode_log(episode_log, seed, episodes)


def median_outcome(episodes: list[dict]) -> dict[str, float]:
    """Each of the task's outcome values (`Task.outcome`: errors in mm, flags 0/1) as its median over `episodes`:
    where the typical one of them ended."""
    keys = sorted({key for e in episodes for key in e.get("outcome", {})})
    values = {key: [e["outcome"][key] for e in episodes if key in e.get("outcome", {})] for key in keys}
    return {key: round(float(statistics.median(v)), 2) for key, v in values.items()}


def read_episode_log(path: Path, first_seed: int, episodes: int) -> list[dict]:
    """The records of the scenes `first_seed` .. `first_seed + episodes - 1` in `path`, in seed order. A last
    batch larger than the episodes left runs scenes past the last one, which lerobot-eval does not count: neither
    do we."""
    by_seed = {}
    for line in path.read_text().splitlines():
        if line.strip():
            record = json.loads(line)
            by_seed.setdefault(int(record["seed"]), record)
    wanted = range(first_seed, first_seed + episodes)
    missing = [seed for seed in wanted if seed not in by_seed]
    if missing:
        raise RuntimeError(f"{path} has no record of the evaluation scenes {missing}")
    return [by_seed[seed] for seed in wanted]


def _converted_stage(args: DemoConfig, out: Path, repo_id: str, dataset_root: Path) -> tuple[str, Path]:
    """The dataset the policy trains on: the demonstrations, or for the other action space their conversion
    through the impedance model with the default gains (kept while it holds every demonstration)."""
    if args.action_space == POLICY_STYLES[args.policy_style]:
        return repo_id, dataset_root
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from wrench_act.control.impedance import ImpedanceGains
    from wrench_act.control.wrench_law import WrenchLawGains
    from wrench_act.scripts.convert import convert_dataset

    converted_repo_id = f"local/{args.task}_{args.policy_style}_{args.action_space}"
    converted_root = out / f"dataset_{args.action_space}"
    episodes = LeRobotDataset(repo_id, root=dataset_root).num_episodes
    if converted_root.exists() and LeRobotDataset(converted_repo_id, root=converted_root).num_episodes == episodes:
        print(f"[1/4] reusing the {args.action_space}-action conversion of the demonstrations", flush=True)
    else:
        if converted_root.exists():  # converted before more demonstrations were added
            shutil.rmtree(converted_root)
        print(f"[1/4] converting the demonstrations to {args.action_space} actions (impedance model) ...", flush=True)
        convert_dataset(repo_id, dataset_root, converted_repo_id, converted_root, ImpedanceGains(), WrenchLawGains())
    args.converted_from = {"repo_id": repo_id, "root": str(dataset_root), "episodes": episodes}
    return converted_repo_id, converted_root


def _backbone_stage(args: DemoConfig, out: Path, repo_id: str, dataset_root: Path) -> Path | None:
    """The weights the policy's backbone starts from (None: random), and `args.backbone_record` saying which."""
    if args.backbone == "shared":
        from wrench_act.scripts.shared_backbone import backbone_path, ensure_shared_backbone

        spec = shared_backbone_spec(args.recipes)
        path = backbone_path(spec)
        action = "reusing" if path.exists() else "building (once per machine)"
        print(f"[2/4] {action} the shared backbone of all tasks, {path} ...", flush=True)
        path, report, built = ensure_shared_backbone(spec, jobs=args.gen_jobs)
        args.backbone_record = {"start": "shared", "path": str(path), "built_this_run": built, **_brief(report)}
        return path
    path = out / "backbone" / f"{args.pretrain_camera}.safetensors"
    if args.pretrain_steps == 0:
        print("[2/4] no backbone pretraining (--pretrain_steps 0)", flush=True)
        args.backbone_record = {"start": "random"}
        return None
    if path.exists():
        pretrained_steps = json.loads(path.with_suffix(".json").read_text())["config"]["steps"]
        _refuse_other_steps(f"{path} was pretrained", pretrained_steps, args.pretrain_steps)
        print(f"[2/4] reusing the backbone pretrained for {pretrained_steps} steps, {path}", flush=True)
    else:
        print(
            f"[2/4] pretraining the backbone for {args.pretrain_steps} steps on {args.pretrain_camera} frames ...",
            flush=True,
        )
        _run(
            [
                sys.executable,  # the very installation this command runs from
                "-m",
                "wrench_act.scripts.pretrain_backbone",
                f"--repo_id={repo_id}",
                f"--root={dataset_root}",
                f"--output={path}",
                f"--camera={args.pretrain_camera}",
                f"--steps={args.pretrain_steps}",
            ],
            out / "pretrain.log",
        )
    report = json.loads(path.with_suffix(".json").read_text())
    args.backbone_record = {"start": "own", "path": str(path), **_brief(report)}
    return path


def _brief(report: dict) -> dict:
    """What a result keeps of a pretraining report: its config, held-out error [mm] and wall time [s]."""
    keys = ("config", "heldout_rms_error_mm", "heldout_rms_error_by_distance", "train_wall_s", "build_wall_s")
    return {k: report[k] for k in keys if k in report}


def measured_result(out: Path, episodes: list[dict], timings: dict[str, float], args: DemoConfig) -> dict:
    """What this run measured and how: recipe, seeds, wall times, success with its 95 % Wilson interval, the
    median per-episode 99th-percentile contact force [N], per-episode outcomes, commit and versions."""
    import numpy as np

    n = len(episodes)
    successes = sum(bool(e["success"]) for e in episodes)
    lo, hi = wilson_interval(successes, n)
    shards = [args.seed + k * SHARD_SEED_STRIDE for k in range(args.gen_jobs)]
    return {
        "task": args.task,
        "policy": args.policy_name,
        "policy_style": args.policy_style,
        "action_space": args.action_space,
        "converted_from": getattr(args, "converted_from", None),
        "recipe": dataclasses.asdict(args.recipe),
        "recipe_differences_from_default": differences_from_default(args.task, args.recipes),
        "recipes_file": str(args.recipes) if args.recipes else "packaged configs/learning_recipes.json",
        "train_config": args.train_config.name,
        "seeds": {
            "demonstrations_first_seed_of_each_shard": shards,
            "demonstration_attempts": _attempted_seeds((args.dataset_dir or out / "dataset").resolve()),
            "evaluation": [args.eval_seed, args.eval_seed + n - 1],
        },
        "backbone": args.backbone_record,
        "wall_s": {k.removesuffix("_s"): round(v, 1) for k, v in timings.items()},
        "wall_total_min": round(sum(timings.values()) / 60, 1),
        "eval": {
            "runner": "stock lerobot-eval on wrench_act_sim, 50 Hz",
            "n_action_steps": args.n_action_steps,
            "episodes": n,
            "successes": successes,
            "success_rate": round(successes / n, 4),
            "wilson95": [round(lo, 4), round(hi, 4)],
            "median_p99_force_n": round(float(np.median([e["p99_force_n"] for e in episodes])), 2),
            "median_outcome_of_failures": median_outcome([e for e in episodes if not e["success"]]),
            "episodes_detail": [
                {
                    "seed": e["seed"],
                    "success": bool(e["success"]),
                    "p99_force_n": round(e["p99_force_n"], 2),
                    "outcome": e.get("outcome", {}),
                }
                for e in episodes
            ],
        },
        **_run_provenance(args),
    }


def _run_provenance(args: DemoConfig) -> dict:
    """`provenance()` with the commit the run started from; a checkout that moved during the run also gives the
    commit it ended at, since stages that started later may have run that code."""
    from wrench_act.provenance import provenance

    record = provenance()
    started = getattr(args, "commit_at_start", record["commit"])
    if started != record["commit"]:
        record["commit_at_end"] = record["commit"]
    record["commit"] = started
    return record


def _attempted_seeds(dataset_root: Path) -> list[list[int]]:
    """[first, last] scene seed that each demonstration shard attempted (failed attempts included)."""
    shards_file = dataset_root / "meta" / "wrench_act_shards.json"
    if not shards_file.exists():
        progress = dataset_root / "meta" / "wrench_act_generation.json"
        shards = [json.loads(progress.read_text())] if progress.exists() else []
    else:
        shards = json.loads(shards_file.read_text())
    return [
        [min(a["seed"] for a in s["attempts"]), max(a["seed"] for a in s["attempts"])] for s in shards if s["attempts"]
    ]


def record_result(result: dict, path: Path) -> None:
    """Put `result` into the task's results file under its policy's name (BW, VP), keeping the others; each
    policy keeps its own provenance, and the file's top level says which run wrote it last."""
    from wrench_act.provenance import write_result

    recorded = json.loads(path.read_text()) if path.exists() else {"task": result["task"], "policies": {}}
    recorded = {"task": recorded["task"], "policies": {**recorded["policies"], result["policy"]: result}}
    run = {key: result[key] for key in ("commit", "commit_at_end", "command", "versions", "machine") if key in result}
    write_result(path, recorded, run)


def summarize(
    result: dict,
    out: Path,
    dataset_root: Path,
    checkpoint: Path,
    eval_dir: Path,
    episode_log: Path,
    args: DemoConfig,
) -> str:
    """The result in a few lines, also written to report.md."""
    ev = result["eval"]
    n, successes = ev["episodes"], ev["successes"]
    lo, hi = ev["wilson95"]
    wall = result["wall_s"]
    record = result["backbone"]
    errors = record.get("heldout_rms_error_mm", {})
    if args.backbone == "shared":  # one line: the errors of this task's objects
        errors = {k.split("/", 1)[1]: v for k, v in errors.items() if k.startswith(f"{args.task}/")}
    backbone_error = ", ".join(f"{k} {v:.1f} mm" for k, v in errors.items()) or "no report"
    starts = {
        "shared": f"the machine's shared backbone ({'built' if record.get('built_this_run') else 'reused'}), "
        f"{record.get('path')}, held-out RMS error {backbone_error}",
        "own": f"pretrained {args.pretrain_steps} steps on {args.pretrain_camera} frames, held-out RMS error "
        f"{backbone_error}",
        "random": "random initialisation",
    }
    videos = sorted(str(p) for p in (eval_dir / "videos").rglob("*.mp4"))
    lines = [
        f"# wrench-act demo: {args.task}, {result['policy']} ({args.policy_style} demonstrations, "
        f"{result['action_space']} actions)",
        "",
        f"- success rate: {successes}/{n} = {100 * successes / n:.0f} % "
        f"(95 % Wilson CI {100 * lo:.0f}-{100 * hi:.0f} %)",
        f"- median 99th-percentile TCP contact force: {ev['median_p99_force_n']:.1f} N",
        f"- demonstrations: {args.episodes} scripted {args.policy_style} episodes from seed {args.seed} "
        f"({args.gen_jobs} shards, shard k from seed + k * {SHARD_SEED_STRIDE}), {dataset_root}"
        + (f"; trained on their {args.action_space}-action conversion" if result["converted_from"] else ""),
        f"- backbone: {starts[record['start']]}",
        f"- policy: wrench_act, {args.train_steps} steps, batch {args.batch_size}, checkpoint {checkpoint}",
        f"- evaluation: lerobot-eval, {n} episodes at 50 Hz, {args.n_action_steps} actions per inference, "
        f"seeds from {args.eval_seed}; {eval_dir / 'eval_info.json'}",
        f"- per-episode contact forces: {episode_log}",
        f"- videos: {videos[0] if videos else 'none'}{f' (+{len(videos) - 1} more)' if len(videos) > 1 else ''}",
        f"- wall time: generate {wall['generate']:.0f} s, convert {wall['convert']:.0f} s, "
        f"pretrain {wall['pretrain']:.0f} s, "
        f"train {wall['train']:.0f} s, eval {wall['eval']:.0f} s, total {result['wall_total_min']:.1f} min",
    ]
    report = "\n".join(lines) + "\n"
    (out / "report.md").write_text(report)
    return report + f"\nreport: {out / 'report.md'}, result: {out / 'result.json'}\n"


if __name__ == "__main__":
    main()

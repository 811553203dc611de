"""`wrench-act-generate`: scripted bilateral demonstrations on the twin, as fast as the machine allows.

It drives the same `ur5e_follower` and `ur5e_bilateral_leader` objects that lerobot-record drives, builds the
dataset features and frames with LeRobot's own functions exactly as lerobot-record does, and only drops the
wall-clock pacing: the twin runs in lockstep, so the data equal a paced recording's. Resumable: rerun the same
command with more episodes and it continues where it stopped (attempt k always uses seed + k).
"""

import dataclasses
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

from lerobot.configs.video import VALID_VIDEO_CODECS

from wrench_act.dataset_card import GENERATION_FILE, SHARDS_FILE, push_with_card, write_card
from wrench_act.features import OBJECT_LABELS_FEATURE, ORACLE_STATE_FEATURE, oracle_state_feature
from wrench_act.ffmpeg_log import quiet_ffmpeg_info
from wrench_act.interrupt import DeferredInterrupt
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.scripts.cli_args import (
    InputError,
    flag,
    non_negative,
    one_of,
    output_dir,
    parse_config,
    positive,
)
from wrench_act.sim.config_twin import self_reset_physics
from wrench_act.sim.demo_disturbance import DemoDisturbance, DisturbanceForce
from wrench_act.sim.operators import OPERATORS, VR_OPERATORS
from wrench_act.sim.tasks import make_task
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig

STYLES = ("bilateral", "vr")  # bilateral: wrench actions from the leader F/T; vr: pose actions from a VR controller

logger = logging.getLogger(__name__)
# Shard k of a sharded generation draws its scenes from seed + k * SHARD_SEED_STRIDE on: disjoint from the other
# shards' as long as no shard needs this many attempts.
SHARD_SEED_STRIDE = 10_000
# LeRobot's encoders, and AV1 by name.
VIDEO_CODECS = tuple(sorted(VALID_VIDEO_CODECS | {"av1"}))


@dataclass
class GenerateConfig:
    """What to generate and where (the flags of `wrench-act-generate`)."""

    # Dataset repo id, e.g. local/peg_insertion_bilateral.
    repo_id: str
    # Dataset directory: created, or resumed when an earlier run of this command made it.
    root: Path = flag(check=output_dir(f"meta/{GENERATION_FILE}"))
    task: str = flag("peg_insertion", check=one_of(sorted(OPERATORS)))
    # "bilateral" (wrench actions, ur5e_bilateral_leader) or "vr" (pose actions, ur5e_vr_pose).
    style: str = flag("bilateral", check=one_of(STYLES))
    num_episodes: int = flag(50, check=positive)
    seed: int = flag(0, check=non_negative)
    fps: int = flag(50, check=positive)
    camera_height: int = flag(96, check=positive)
    camera_width: int = flag(128, check=positive)
    # Simulated time the operator keeps the part seated after success before the episode ends (s).
    hold_after_success_s: float = flag(0.5, check=non_negative)
    # Keep failed attempts too (they are usually discarded from demonstration data).
    keep_failures: bool = False
    # H.264 rather than LeRobot's AV1 default: faster to encode and smaller at these image sizes
    # (docs/performance.md); torchcodec decodes both.
    vcodec: str = flag("h264", check=one_of(VIDEO_CODECS))
    # Also record `observation.environment_state`: the task's object positions from the simulator (oracle
    # perception, for experiments that separate learning the force behaviour from learning to see).
    oracle_state: bool = False
    # Also record `twin.object_positions`: the same object positions as labels outside the observation
    # namespace, which no policy takes as an input; they pretrain the camera backbone.
    object_labels: bool = False
    # A random force added to what the follower executes (per-axis standard deviation, N, base frame; 0: none)
    # while the dataset records the operator's command, so the demonstrations show recoveries (DART;
    # `wrench_act.sim.demo_disturbance`). Its correlation time in s.
    disturbance_force_n: float = flag(0.0, check=non_negative)
    disturbance_time_constant_s: float = flag(0.3, check=positive)
    push_to_hub: bool = False
    private: bool = False
    # Show a progress bar (off when several datasets are generated side by side).
    progress: bool = True

    def check(self) -> None:
        """Rules across fields, for the command line."""
        if self.style == "vr" and self.task not in VR_OPERATORS:
            vr_tasks = sorted(VR_OPERATORS)
            raise ValueError(f"argument --task: no VR operator for {self.task!r} (with --style vr: {vr_tasks})")


def _features(robot: UR5eFollower) -> dict:
    """Dataset features computed exactly as lerobot-record computes them (default processors, videos on)."""
    from lerobot.datasets import aggregate_pipeline_dataset_features, create_initial_features
    from lerobot.processor import make_default_processors
    from lerobot.utils.feature_utils import combine_feature_dicts

    teleop_action_processor, _, robot_observation_processor = make_default_processors()
    return combine_feature_dicts(
        aggregate_pipeline_dataset_features(
            pipeline=teleop_action_processor,
            initial_features=create_initial_features(action=robot.action_features),
            use_videos=True,
        ),
        aggregate_pipeline_dataset_features(
            pipeline=robot_observation_processor,
            initial_features=create_initial_features(observation=robot.observation_features),
            use_videos=True,
        ),
    )


def _open_dataset(cfg: GenerateConfig, robot: UR5eFollower):
    from lerobot.configs.video import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    encoder = RGBEncoderConfig(vcodec=cfg.vcodec)
    progress = cfg.root / "meta" / GENERATION_FILE
    if progress.exists():
        state = json.loads(progress.read_text())
        wanted = {
            "task": cfg.task,
            "fps": cfg.fps,
            "seed": cfg.seed,
            "style": cfg.style,
            "oracle_state": cfg.oracle_state,
            "object_labels": cfg.object_labels,
            "disturbance_force_n": cfg.disturbance_force_n,
            "disturbance_time_constant_s": cfg.disturbance_time_constant_s,
        }
        # Fields that older progress files do not have.
        defaults = {
            "style": "bilateral",
            "oracle_state": False,
            "object_labels": False,
            "disturbance_force_n": 0.0,
            "disturbance_time_constant_s": 0.3,
        }
        found = {key: state.get(key, defaults.get(key)) for key in wanted}
        if found != wanted:
            raise InputError(f"--root {cfg.root} was generated with {found}; it cannot be resumed with {wanted}")
        dataset = LeRobotDataset.resume(cfg.repo_id, root=cfg.root, rgb_encoder=encoder, streaming_encoding=True)
        return dataset, state
    if cfg.root.exists() and any(cfg.root.iterdir()):
        raise InputError(f"--root {cfg.root} holds something else (not made by wrench-act-generate); choose another")
    features = _features(robot)
    if cfg.oracle_state:
        features[ORACLE_STATE_FEATURE] = oracle_state_feature(make_task(cfg.task).oracle_state_names())
    if cfg.object_labels:
        features[OBJECT_LABELS_FEATURE] = oracle_state_feature(make_task(cfg.task).oracle_state_names())
    dataset = LeRobotDataset.create(
        cfg.repo_id,
        cfg.fps,
        root=cfg.root,
        robot_type=robot.name,
        features=features,
        use_videos=True,
        rgb_encoder=encoder,
        streaming_encoding=True,
    )
    state = {
        "task": cfg.task,
        "style": cfg.style,
        "fps": cfg.fps,
        "seed": cfg.seed,
        "oracle_state": cfg.oracle_state,
        "object_labels": cfg.object_labels,
        "disturbance_force_n": cfg.disturbance_force_n,
        "disturbance_time_constant_s": cfg.disturbance_time_constant_s,
        "next_attempt": 0,
        "attempts": [],
    }
    return dataset, state


def _run_episode(
    robot: UR5eFollower,
    teleop: UR5eBilateralLeader | UR5eVRPose,
    dataset,
    cfg: GenerateConfig,
    seed: int,
    interrupt: DeferredInterrupt,
) -> dict:
    """One attempt from a fresh scene; frames go to the dataset buffer. Returns the attempt's record. A signal
    deferred by `interrupt` raises `KeyboardInterrupt` before the next step."""
    from lerobot.utils.feature_utils import build_dataset_frame

    robot.reset_scene(seed)
    twin = robot.arm.twin
    description = twin.task.description
    max_steps = round(twin.task.time_limit_s * cfg.fps)
    oracle_names = twin.task.oracle_state_names()
    hold_steps = round(cfg.hold_after_success_s * cfg.fps)
    push = DisturbanceForce(
        DemoDisturbance(cfg.disturbance_force_n, cfg.disturbance_time_constant_s), seed, 1 / cfg.fps
    )
    success_step = None
    for step in range(max_steps):
        interrupt.raise_if_requested()
        obs = robot.get_observation()
        # Where the objects are when the observation is taken (m, base frame).
        objects = twin.task.oracle_state(twin.model, twin.data) if cfg.oracle_state or cfg.object_labels else None
        if cfg.oracle_state:  # by value name, as build_dataset_frame gathers observation.environment_state
            obs |= dict(zip(oracle_names, objects.tolist(), strict=True))
        action = teleop.get_action()  # the operator's command: the recorded action
        robot.send_action(push.disturb(action, robot.config.impedance))
        frame = {
            **build_dataset_frame(dataset.features, obs, prefix="observation"),
            **build_dataset_frame(dataset.features, action, prefix="action"),
            "task": description,
        }
        if cfg.object_labels:
            frame[OBJECT_LABELS_FEATURE] = objects.astype("float32")
        dataset.add_frame(frame)
        if success_step is None and twin.is_success():
            success_step = step
        if success_step is not None and step - success_step >= hold_steps:
            break
    return {"seed": seed, "success": success_step is not None, "frames": step + 1}


def generate(cfg: GenerateConfig) -> Path:
    """Generate until the dataset holds `cfg.num_episodes` episodes; returns the dataset root."""
    from datasets.utils.logging import disable_progress_bar
    from tqdm import tqdm

    # One line of progress: no per-episode FFmpeg settings, no Hugging Face `datasets` bar per saved episode.
    quiet_ffmpeg_info()
    disable_progress_bar()

    twin_id = f"generate-{time.monotonic_ns()}"
    # Lockstep has no pauses to read as a scene reset; episodes are reset explicitly.
    physics = self_reset_physics()
    if cfg.style not in STYLES:
        raise ValueError(f"unknown demonstration style {cfg.style!r}; available: {list(STYLES)}")
    robot = UR5eFollower(
        UR5eFollowerConfig(
            action_space="wrench" if cfg.style == "bilateral" else "pose",
            task=cfg.task,
            seed=cfg.seed,
            camera_height=cfg.camera_height,
            camera_width=cfg.camera_width,
            twin_id=twin_id,
            twin_physics=physics,
        )
    )
    if cfg.style == "bilateral":
        teleop = UR5eBilateralLeader(UR5eBilateralLeaderConfig(task=cfg.task, seed=cfg.seed, twin_id=twin_id))
    else:
        teleop = UR5eVRPose(UR5eVRPoseConfig(task=cfg.task, seed=cfg.seed, twin_id=twin_id))
    dataset, state = _open_dataset(cfg, robot)
    progress_path = cfg.root / "meta" / GENERATION_FILE
    progress_path.write_text(json.dumps(state, indent=1))  # from now on the folder is ours, and resumable
    teleop.connect()
    robot.connect()
    t0, sim_s = time.perf_counter(), 0.0
    bar = tqdm(
        total=cfg.num_episodes,
        initial=dataset.num_episodes,
        desc=f"{cfg.task} {cfg.style} demos",
        unit="ep",
        disable=not cfg.progress,
    )
    with DeferredInterrupt() as interrupt:  # SIGINT / SIGTERM stop the loop at a step, never inside add_frame
        try:
            while dataset.num_episodes < cfg.num_episodes:
                attempt = state["next_attempt"]
                record = _run_episode(robot, teleop, dataset, cfg, cfg.seed + attempt, interrupt)
                sim_s += record["frames"] / cfg.fps
                if record["success"] or cfg.keep_failures:
                    dataset.save_episode()
                    bar.update(1)
                else:
                    dataset.clear_episode_buffer()
                state["next_attempt"] = attempt + 1
                state["attempts"].append(record)
                progress_path.write_text(json.dumps(state, indent=1))
                bar.set_postfix(real_time_x=f"{sim_s / (time.perf_counter() - t0):.1f}")
        finally:
            bar.close()
            dataset.finalize()
            robot.disconnect()
            teleop.disconnect()
    write_card(cfg.root, cfg.repo_id)
    if cfg.push_to_hub:
        push_with_card(dataset, private=cfg.private)
    return cfg.root


def shard_configs(cfg: GenerateConfig, shards: int, work_dir: Path) -> list[GenerateConfig]:
    """`cfg` split into `shards` datasets under `work_dir`, with disjoint seed ranges and episode counts that sum to
    `cfg.num_episodes`."""
    shards = max(1, min(shards, cfg.num_episodes))
    counts = [cfg.num_episodes // shards + (k < cfg.num_episodes % shards) for k in range(shards)]
    return [
        dataclasses.replace(
            cfg,
            repo_id=f"{cfg.repo_id}_shard{k}",
            root=work_dir / f"shard{k}",
            num_episodes=count,
            seed=cfg.seed + k * SHARD_SEED_STRIDE,
            push_to_hub=False,
            progress=False,
        )
        for k, count in enumerate(counts)
    ]


def generate_sharded(cfg: GenerateConfig, shards: int, work_dir: Path) -> Path:
    """Generate `cfg` as `shards` datasets side by side (one process each, about one per core), then merge them
    into `cfg.root` with LeRobot's `aggregate_datasets`. Interrupted, the shards resume; the merged dataset
    appears at `cfg.root` only once it is complete, and the shards are then deleted (their seeds and attempts
    are kept in `meta/wrench_act_shards.json`)."""
    import shutil

    from lerobot.datasets.aggregate import aggregate_datasets

    from wrench_act.scripts.worker_pool import worker_pool

    if (cfg.root / "meta" / "info.json").exists():
        found = json.loads((cfg.root / "meta" / "info.json").read_text())["total_episodes"]
        if found != cfg.num_episodes:
            raise InputError(
                f"--root {cfg.root} holds {found} merged episodes, not the {cfg.num_episodes} asked for; "
                "choose another folder"
            )
        return cfg.root
    parts = shard_configs(cfg, shards, work_dir)
    with worker_pool(len(parts)) as submit:
        for future in [submit(generate, part) for part in parts]:
            future.result()
    merging = work_dir / "merged"
    shutil.rmtree(merging, ignore_errors=True)  # a merge that was interrupted starts again
    quiet_ffmpeg_info()  # the merge remuxes every video
    aggregate_datasets([p.repo_id for p in parts], cfg.repo_id, roots=[p.root for p in parts], aggr_root=merging)
    record = [
        {"repo_id": p.repo_id, "seed": p.seed, **json.loads((p.root / "meta" / GENERATION_FILE).read_text())}
        for p in parts
    ]
    (merging / "meta" / SHARDS_FILE).write_text(json.dumps(record, indent=1))
    write_card(merging, cfg.repo_id)
    cfg.root.parent.mkdir(parents=True, exist_ok=True)
    if cfg.root.exists():
        cfg.root.rmdir()  # empty: a non-empty root is refused above or by the command's argument check
    merging.rename(cfg.root)
    shutil.rmtree(work_dir)
    return cfg.root


def parse_args(argv: list[str] | None = None) -> GenerateConfig:
    return parse_config(GenerateConfig, argv, "wrench-act-generate")


def main(argv: list[str] | None = None) -> None:
    from wrench_act.scripts.cli_args import run

    logging.basicConfig(level=logging.INFO)
    cfg = parse_args(argv)
    run("wrench-act-generate", lambda: print(f"dataset: {generate(cfg)}"))


if __name__ == "__main__":
    main()

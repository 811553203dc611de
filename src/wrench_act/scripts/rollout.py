"""`wrench-act-rollout`: run a trained policy on `ur5e_follower` at 50 Hz and record its episodes.

    wrench-act-rollout --robot.type=ur5e_follower --policy.path=outputs/train/checkpoints/last/pretrained_model \
      --dataset.repo_id=local/rollout_peg --dataset.root=outputs/rollout_peg --dataset.fps=50 \
      --dataset.num_episodes=5 --dataset.episode_time_s=10 --dataset.single_task="Insert the peg into the hole." \
      --dataset.push_to_hub=false --inference.mode=async

Any backend (`--robot.backend=twin`, the fake UR controller, the real arm) and either action space (wrench or
pose). On the twin, simulated time follows the wall clock (`twin_physics.clock=wall`), so timing means what it
means on the arm. Inference schedules (`--inference.mode`, `--inference.inference_hz`): see
`wrench_act.rollout.schedule`. Keyboard: right arrow ends an episode, left arrow re-records it, Esc stops.

Why not stock `lerobot-rollout`: in LeRobot 0.6.1 it keeps only robot features ending in `.pos` or `.vel`
(`lerobot/rollout/context.py`, the `observation_features_hw` and `action_features_hw` filters), so this robot's
`ee.*`/`ft.*` state and `wrench.*` action never reach the policy or the dataset; and its inference engines are
chosen by `isinstance` in `lerobot/rollout/inference/factory.py`, so no schedule can be added from a plugin. This
command is built from the same LeRobot parts: a draccus config with `--policy.path`, the policy class and its
saved pre/post processors, `build_dataset_frame`, `LeRobotDataset`, `VideoEncodingManager` and the keyboard
events. Every exit path disconnects the robot (force mode stopped) and finalizes the dataset.
"""

import json
import logging
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.configs.policies import PreTrainedConfig
from lerobot.robots import RobotConfig

from wrench_act.errors import PayloadNotCheckedError, ZeroingRefusedError
from wrench_act.interrupt import DeferredInterrupt
from wrench_act.policies.wrench_act.inference_engine import InferenceEngine
from wrench_act.rollout.schedule import InferenceSchedule
from wrench_act.scripts.cli_args import DEBUG_ENV, INTERRUPTED, USAGE_ERROR

logger = logging.getLogger(__name__)


@dataclass
class RolloutDatasetConfig(DatasetRecordConfig):
    """LeRobot's recording settings, at this robot's 50 Hz control rate by default."""

    fps: int = 50


@dataclass
class RolloutConfig:
    robot: RobotConfig
    dataset: RolloutDatasetConfig
    # Loaded from --policy.path (a lerobot-train `pretrained_model` folder); its fields can be overridden.
    policy: PreTrainedConfig | None = None
    inference: InferenceSchedule = field(default_factory=InferenceSchedule)
    device: str = "cpu"
    # Torch intra-op threads for inference; 1 leaves the other core to the 50 Hz loop on a 2-core machine. None:
    # torch's default.
    torch_threads: int | None = 1
    # Which engine runs the network (eager, compile, onnxruntime; channels_last, int8_linear, bf16), set on load.
    engine: InferenceEngine = field(default_factory=InferenceEngine)
    # Infer in a process of its own (no GIL shared with the 50 Hz loop); false: in this process (a debugger).
    policy_process: bool = True
    play_sounds: bool = False
    # On a real arm, re-zero the F/T sensor at the end of each reset phase, at rest and unloaded (it drifts with
    # temperature); a tool still touched then keeps the old zero, with a warning.
    rezero_force_sensor: bool = True
    # Per-episode loop timing (deadline misses, stale steps, action age, re-inference rate) as JSON; None: logged only.
    timing_log_path: str | None = None

    def __post_init__(self) -> None:
        if self.dataset.num_episodes <= 0 or self.dataset.episode_time_s <= 0:
            raise ValueError(
                f"--dataset.num_episodes ({self.dataset.num_episodes}) and --dataset.episode_time_s "
                f"({self.dataset.episode_time_s}) must be positive"
            )
        if self.dataset.fps != self.inference.control_hz:
            raise ValueError(
                f"--dataset.fps ({self.dataset.fps}) must equal --inference.control_hz ({self.inference.control_hz})"
            )
        root = self.dataset.root
        if root is not None and Path(root).expanduser().exists():
            raise ValueError(f"--dataset.root {root} exists already: a rollout records a new dataset in a new folder")
        policy_path = parser.get_path_arg("policy")
        if policy_path and policy_path.startswith(("/", ".", "~")) and not Path(policy_path).expanduser().is_dir():
            # A local path, not a hub id (owner/name): never sent to the hub.
            raise ValueError(f"--policy.path {policy_path}: no such folder (a lerobot-train pretrained_model folder)")
        if policy_path:
            overrides = parser.get_cli_overrides("policy") or []
            self.policy = PreTrainedConfig.from_pretrained(policy_path, cli_overrides=overrides)
            self.policy.pretrained_path = Path(policy_path)
        if self.policy is None:
            raise ValueError("--policy.path is required: a lerobot-train checkpoint's pretrained_model folder")
        if self.robot.type != "ur5e_follower":
            raise ValueError(f"wrench-act-rollout drives ur5e_follower, not {self.robot.type!r}")
        if self.robot.backend == "twin":
            # As on the arm: time runs on while the loop computes, and the cameras stream on their own.
            if self.robot.twin_physics.clock != "wall":
                logger.info("twin backend: simulated time follows the wall clock during a rollout")
                self.robot.twin_physics.clock = "wall"
            self.robot.twin_physics.render_in_background = True

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]


_PARSED = {"config": False}  # set once draccus has built the config: errors before that are bad input


@parser.wrap()
def rollout(cfg: RolloutConfig):
    _PARSED["config"] = True
    from lerobot.datasets import LeRobotDataset, VideoEncodingManager
    from lerobot.robots.utils import make_robot_from_config
    from lerobot.utils.feature_utils import hw_to_dataset_features
    from lerobot.utils.keyboard_input import init_keyboard_listener
    from lerobot.utils.utils import log_say

    from wrench_act.rollout.loop import run_episode
    from wrench_act.rollout.policy import PolicyChunks, PolicyProcess
    from wrench_act.rollout.schedule import make_schedule

    # Policy first: a bad --policy.path fails before the robot moves.
    robot = make_robot_from_config(cfg.robot)
    # Nobody holds the arm: a wrong payload would move it as the tool turns, and the policy would read the drift.
    robot.require_payload_check("wrench-act-rollout refuses to run a policy on it")
    predictor_type = PolicyProcess if cfg.policy_process else PolicyChunks
    load_start_s = time.monotonic()
    predictor = predictor_type(
        cfg.policy, cfg.device, cfg.dataset.single_task, robot.name, cfg.torch_threads, cfg.engine
    )
    logger.info("policy ready in %.1f s, engine %s", time.monotonic() - load_start_s, cfg.engine.name)
    use_video = cfg.dataset.video
    n_cameras = sum(isinstance(shape, tuple) for shape in robot.observation_features.values())  # (h, w, 3) each
    features = {
        **hw_to_dataset_features(robot.action_features, "action", use_video),
        **hw_to_dataset_features(robot.observation_features, "observation", use_video),
    }
    dataset = LeRobotDataset.create(
        cfg.dataset.repo_id,
        cfg.dataset.fps,
        root=cfg.dataset.root,
        robot_type=robot.name,
        features=features,
        use_videos=use_video,
        image_writer_processes=cfg.dataset.num_image_writer_processes,
        image_writer_threads=cfg.dataset.num_image_writer_threads_per_camera * n_cameras,
        batch_encoding_size=cfg.dataset.video_encoding_batch_size,
        rgb_encoder=cfg.dataset.rgb_encoder,
        streaming_encoding=cfg.dataset.streaming_encoding,
        encoder_queue_maxsize=cfg.dataset.encoder_queue_maxsize,
        encoder_threads=cfg.dataset.encoder_threads,
    )
    schedule = make_schedule(predictor, cfg.inference, time.monotonic, predictor.chunk_size)
    listener, events = None, {"exit_early": False, "stop_recording": False, "rerecord_episode": False}
    timings: list[dict] = []
    with DeferredInterrupt() as interrupt:  # Ctrl-C ends the loop at a step, never inside add_frame
        try:
            robot.connect()
            listener, events = init_keyboard_listener()
            with VideoEncodingManager(dataset):
                while dataset.num_episodes < cfg.dataset.num_episodes and not events["stop_recording"]:
                    log_say(f"Rollout episode {dataset.num_episodes}", cfg.play_sounds)
                    predictor.reset()
                    schedule.reset()
                    timing = run_episode(
                        robot,
                        schedule,
                        dataset.features,
                        cfg.inference.control_hz,
                        cfg.dataset.episode_time_s,
                        on_frame=lambda frame: dataset.add_frame({**frame, "task": cfg.dataset.single_task}),
                        events=events,
                        interrupt=interrupt,
                    )
                    robot.release()
                    events["exit_early"] = False
                    if events["rerecord_episode"]:
                        events["rerecord_episode"] = False
                        dataset.clear_episode_buffer()
                    else:
                        dataset.save_episode()
                        timings.append(timing.summary())
                        logger.info("episode %d: %s", dataset.num_episodes - 1, json.dumps(timings[-1]))
                    if dataset.num_episodes < cfg.dataset.num_episodes and not events["stop_recording"]:
                        _reset_phase(robot, cfg, dataset.num_episodes, events, interrupt)
        finally:
            schedule.close()
            if isinstance(predictor, PolicyProcess):
                predictor.close()
            dataset.finalize()
            if robot.is_connected:
                robot.disconnect()
            logger.info("%s keeps %d saved episodes", cfg.dataset.root or cfg.dataset.repo_id, dataset.num_episodes)
            if listener is not None:
                listener.stop()
            if cfg.timing_log_path is not None:
                Path(cfg.timing_log_path).write_text(json.dumps({"episodes": timings}, indent=2))
    if cfg.dataset.push_to_hub and dataset.num_episodes > 0:
        dataset.push_to_hub(tags=cfg.dataset.tags, private=cfg.dataset.private)
    return dataset


def _reset_phase(
    robot, cfg: RolloutConfig, episode: int, events: dict[str, bool], interrupt: DeferredInterrupt
) -> None:
    """Between episodes: the twin makes a fresh scene at once; on a real arm, the arm rests at zero wrench plus
    damping for `reset_time_s` while a person resets the scene (right arrow ends the wait), then its F/T sensor
    is re-zeroed at rest."""
    if robot.reset_scene(cfg.robot.seed + episode):
        return
    end_s = time.monotonic() + cfg.dataset.reset_time_s
    while time.monotonic() < end_s and not (events["exit_early"] or events["stop_recording"]):
        interrupt.raise_if_requested()
        time.sleep(0.05)
    events["exit_early"] = False
    if cfg.rezero_force_sensor and not events["stop_recording"]:
        try:
            robot.rezero_force_sensor()
        except ZeroingRefusedError as exc:
            logger.warning("%s", exc)


def main() -> None:
    from lerobot.utils.import_utils import register_third_party_plugins
    from lerobot.utils.utils import init_logging

    init_logging()
    register_third_party_plugins()
    try:
        rollout()
    except KeyboardInterrupt:
        if os.environ.get(DEBUG_ENV) == "1":
            raise
        # The rollout's own clean-up has run: force mode stopped, the saved episodes finalized (logged above).
        sys.stderr.write("wrench-act-rollout: interrupted; the episode in progress was dropped\n")
        raise SystemExit(INTERRUPTED) from None
    except Exception as exc:
        # Bad input (draccus's parse, or a refusal before anything connects) is one line; a failure after it raises.
        bad_input = not _PARSED["config"] or isinstance(exc, PayloadNotCheckedError)
        if not bad_input or os.environ.get(DEBUG_ENV) == "1":
            raise
        # draccus wraps the config's own error in its "Couldn't instantiate class" line: report the root cause.
        while exc.__cause__ is not None or exc.__context__ is not None:
            exc = exc.__cause__ or exc.__context__
        message = " ".join(str(exc).split())
        sys.stderr.write(f"wrench-act-rollout: error: {message}\n")
        raise SystemExit(USAGE_ERROR) from None


if __name__ == "__main__":
    main()

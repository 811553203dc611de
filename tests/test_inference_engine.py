"""The inference engines (`wrench_act.policies.wrench_act.inference_engine`) on a checkpoint of the main job's
architecture (configs/train_wrench_act_cpu.json: small ACT, wrist camera 96 x 128, state) trained by stock
lerobot-train: on 100 recorded frames, an accelerated engine commands what eager PyTorch commands."""

from pathlib import Path

import numpy as np
import pytest

from tests.cli import generate_dataset, train_briefly
from wrench_act.features import WRENCH_ACTION_NAMES

pytestmark = pytest.mark.slow

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FORCE_TOLERANCE_N, TORQUE_TOLERANCE_NM = 0.05, 0.005
FRAMES = 100


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict]]:
    """(the checkpoint, 100 observation frames as the rollout loop builds them from the robot)."""
    from lerobot.datasets import LeRobotDataset

    tmp = tmp_path_factory.mktemp("engine")
    generate_dataset(tmp / "data", "local/peg", 2, 0, 96, 128)
    checkpoint = train_briefly(
        "local/peg", tmp / "data", tmp / "train", f"--config_path={CONFIGS / 'train_wrench_act_cpu.json'}"
    )
    dataset = LeRobotDataset("local/peg", root=tmp / "data")
    frames = []
    for index in np.linspace(0, dataset.num_frames - 1, FRAMES).astype(int):
        item = dataset[int(index)]
        frame = {"observation.state": item["observation.state"].numpy()}
        for key in dataset.meta.camera_keys:  # back to the camera's (H, W, 3) uint8 frame
            frame[key] = (item[key].permute(1, 2, 0) * 255).round().byte().numpy()
        frames.append(frame)
    return checkpoint, frames


def _chunks(checkpoint: Path, frames: list[dict], engine) -> np.ndarray:
    from lerobot.configs.policies import PreTrainedConfig

    from wrench_act.rollout.policy import PolicyChunks

    config = PreTrainedConfig.from_pretrained(checkpoint)
    config.pretrained_path = checkpoint
    chunks = PolicyChunks(config, "cpu", "Insert the peg into the hole.", "ur5e_follower", 1, engine)
    return np.stack([chunks(frame) for frame in frames])


@pytest.fixture(scope="module")
def eager_chunks(recorded) -> np.ndarray:
    from wrench_act.policies.wrench_act.inference_engine import InferenceEngine

    return _chunks(*recorded, InferenceEngine())


@pytest.mark.parametrize(
    "engine", ["eager+channels_last", "onnxruntime", "compile+channels_last"], ids=lambda name: name
)
def test_an_accelerated_engine_commands_the_eager_policy_s_wrench(recorded, eager_chunks, engine) -> None:
    from wrench_act.policies.wrench_act.inference_engine import InferenceEngine

    chunks = _chunks(*recorded, InferenceEngine.parse(engine))
    assert chunks.shape == eager_chunks.shape == (FRAMES, 50, len(WRENCH_ACTION_NAMES))
    error = np.abs(chunks - eager_chunks).max(axis=(0, 1))
    assert error[:3].max() < FORCE_TOLERANCE_N and error[3:6].max() < TORQUE_TOLERANCE_NM, error
    assert np.abs(eager_chunks[..., :3]).max() > 10 * FORCE_TOLERANCE_N, "the check compares real forces"


def test_int8_linear_layers_change_the_wrench_by_a_bounded_amount(recorded, eager_chunks) -> None:
    """Dynamic int8 quantisation is opt-in because it changes the numbers: by how much is pinned here (measured
    on this checkpoint, docs/performance.md), so a broken quantisation (a wrong scale) cannot pass."""
    from wrench_act.policies.wrench_act.inference_engine import InferenceEngine

    chunks = _chunks(*recorded, InferenceEngine(int8_linear=True))
    error = np.abs(chunks - eager_chunks).max(axis=(0, 1))
    assert 0.0 < error[:3].max() < 1.0 and error[3:6].max() < 0.1, error

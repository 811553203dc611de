"""The twin's object positions in a dataset. As labels (`--object-labels`) they sit outside the observation
namespace, so any LeRobot policy trained on the dataset runs in the env's default and on a robot. As oracle
perception (`--oracle-state`, an option for experiments, never a default) `observation.environment_state` holds
them, in the generated dataset and in the env, and nothing else changes."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from lerobot.utils.constants import OBS_ENV_STATE

from tests.cli import generate_dataset, run_cli, train_briefly
from wrench_act.envs import WrenchActSimEnvConfig
from wrench_act.features import CAMERA_NAMES, OBJECT_LABELS_FEATURE, ORACLE_STATE_FEATURE
from wrench_act.sim.config_twin import TwinConfig
from wrench_act.sim.twin import Ur5eTwin

H, W = 32, 48
SEED = 21


def _hole_for_scene(seed: int) -> np.ndarray:
    twin = Ur5eTwin(TwinConfig(task="peg_insertion"))
    twin.reset(seed)
    return twin.goal()["hole_top"]


def _generate(root: Path, *extra: str) -> dict:
    return generate_dataset(root, "local/oracle_test", 1, SEED, H, W, *extra)


@pytest.fixture(scope="module")
def plain_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("plain") / "ds"
    _generate(root)
    return root


@pytest.fixture(scope="module")
def oracle_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("oracle") / "ds"
    _generate(root, "--oracle-state")
    return root


@pytest.fixture(scope="module")
def labels_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("labels") / "ds"
    _generate(root, "--object-labels")
    return root


@pytest.mark.slow
def test_object_labels_add_exactly_the_hole_position_outside_the_observations(
    labels_root: Path, plain_root: Path
) -> None:
    from lerobot.utils.feature_utils import dataset_to_policy_features

    plain = json.loads((plain_root / "meta" / "info.json").read_text())["features"]
    labelled = json.loads((labels_root / "meta" / "info.json").read_text())["features"]

    assert set(labelled) - set(plain) == {OBJECT_LABELS_FEATURE}
    assert {k: v for k, v in labelled.items() if k != OBJECT_LABELS_FEATURE} == plain
    assert labelled[OBJECT_LABELS_FEATURE]["names"] == ["hole_top.x", "hole_top.y", "hole_top.z"]
    assert dataset_to_policy_features(labelled) == dataset_to_policy_features(plain), "no policy input changes"
    frames = pd.concat(pd.read_parquet(p) for p in sorted((labels_root / "data").rglob("*.parquet")))
    values = np.stack(frames[OBJECT_LABELS_FEATURE].to_numpy())
    np.testing.assert_allclose(values, np.broadcast_to(_hole_for_scene(SEED), values.shape), atol=1e-6)


@pytest.mark.slow
def test_stock_act_trained_on_a_labelled_dataset_runs_in_the_env_with_its_default_observations(
    labels_root: Path, tmp_path: Path
) -> None:
    """A new user's first try: LeRobot's own `act` on the main job's kind of dataset, then stock lerobot-eval on
    wrench_act_sim without the oracle option (the labels must not have become a policy input)."""
    checkpoint = train_briefly(
        "local/oracle_test",
        labels_root,
        tmp_path / "train",
        "--policy.type=act",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--policy.pretrained_backbone_weights=null",  # offline: no ImageNet download
        "--dataset.video_backend=pyav",
    )
    inputs = json.loads((checkpoint / "config.json").read_text())["input_features"]
    assert sorted(inputs) == sorted(["observation.state"] + [f"observation.images.{c}" for c in CAMERA_NAMES])

    log = tmp_path / "episodes.jsonl"
    evaluation = run_cli(
        "lerobot-eval",
        f"--policy.path={checkpoint}",
        "--env.type=wrench_act_sim",
        f"--env.camera_height={H}",
        f"--env.camera_width={W}",
        "--env.episode_length=20",
        f"--env.episode_log={log}",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        f"--output_dir={tmp_path / 'eval'}",
    )
    assert evaluation.returncode == 0, evaluation.stdout[-3000:]
    assert "KeyError" not in evaluation.stdout
    assert len(log.read_text().splitlines()) == 1


@pytest.mark.slow
def test_oracle_generation_adds_exactly_the_environment_state_with_the_hole_position(
    oracle_root: Path, plain_root: Path
) -> None:
    plain = json.loads((plain_root / "meta" / "info.json").read_text())["features"]
    oracle = json.loads((oracle_root / "meta" / "info.json").read_text())["features"]

    assert set(oracle) - set(plain) == {ORACLE_STATE_FEATURE}
    assert {k: v for k, v in oracle.items() if k != ORACLE_STATE_FEATURE} == plain
    feature = oracle[ORACLE_STATE_FEATURE]
    assert feature["names"] == ["hole_top.x", "hole_top.y", "hole_top.z"] and feature["shape"] == [3]
    frames = pd.concat(pd.read_parquet(p) for p in sorted((oracle_root / "data").rglob("*.parquet")))
    values = np.stack(frames[ORACLE_STATE_FEATURE].to_numpy())
    np.testing.assert_allclose(values, np.broadcast_to(_hole_for_scene(SEED), values.shape), atol=1e-6)


def test_env_oracle_option_observes_the_hole_under_lerobot_s_environment_state_key() -> None:
    from lerobot.envs.utils import preprocess_observation
    from lerobot.utils.constants import OBS_ENV_STATE

    assert "environment_state" not in WrenchActSimEnvConfig(camera_height=H, camera_width=W).features
    cfg = WrenchActSimEnvConfig(camera_height=H, camera_width=W, oracle_state=True)
    assert cfg.features_map["environment_state"] == ORACLE_STATE_FEATURE == OBS_ENV_STATE
    vec = cfg.create_envs(1)["wrench_act_sim"][0]
    try:
        obs, _ = vec.reset(seed=[SEED])
        np.testing.assert_allclose(obs["environment_state"][0], _hole_for_scene(SEED), atol=1e-6)
        batch = preprocess_observation(obs)
        np.testing.assert_allclose(batch[OBS_ENV_STATE][0].numpy(), _hole_for_scene(SEED), atol=1e-6)
    finally:
        vec.close()


def _policy_inputs(root: Path, **config_fields) -> tuple[dict, list[str]]:
    """The input features of a wrench_act policy built by LeRobot's `make_policy` on the dataset at `root`, and
    the video keys the dataset still decodes afterwards."""
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies import make_policy

    from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig

    meta = LeRobotDatasetMetadata("local/oracle_test", root=root)
    policy = make_policy(WrenchACTConfig(device="cpu", dim_model=32, dim_feedforward=64, **config_fields), ds_meta=meta)
    return policy.config.input_features, meta.video_keys


@pytest.mark.slow
def test_default_policy_ignores_the_oracle_state_of_a_dataset_that_has_it(oracle_root: Path) -> None:
    inputs, decoded = _policy_inputs(oracle_root)
    assert OBS_ENV_STATE not in inputs
    assert sorted(inputs) == sorted(["observation.state"] + [f"observation.images.{c}" for c in CAMERA_NAMES])
    assert len(decoded) == len(CAMERA_NAMES)


@pytest.mark.slow
def test_oracle_policy_without_cameras_sees_state_and_object_positions_and_decodes_no_video(oracle_root: Path) -> None:
    inputs, decoded = _policy_inputs(oracle_root, use_oracle_state=True, camera_names=[])
    assert sorted(inputs) == ["observation.environment_state", "observation.state"]
    assert decoded == [], "cameras the policy does not see are not decoded in training"


@pytest.mark.slow
def test_policy_with_a_camera_subset_sees_only_those_cameras(oracle_root: Path) -> None:
    inputs, decoded = _policy_inputs(oracle_root, camera_names=["wrist"])
    assert sorted(inputs) == ["observation.images.wrist", "observation.state"]
    assert decoded == ["observation.images.wrist"]


@pytest.mark.slow
def test_oracle_policy_on_a_dataset_without_object_positions_says_how_to_record_them(plain_root: Path) -> None:
    with pytest.raises(ValueError, match="--oracle_state"):
        _policy_inputs(plain_root, use_oracle_state=True)
